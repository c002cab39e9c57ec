#!/usr/bin/env bash
# Build the Blender extension: target/addon/tessera-<version>.zip (the add-on of
# blender_addon/ with the `tessera` wheel bundled under wheels/). Prints the zip's path on
# its last line. Install it with Edit > Preferences > Get Extensions > Install from Disk.
#
# The wheel comes from the Python module's own build path (ffi/python/build_wheel.sh), or
# from $TESSERA_WHEEL (an already built wheel). The package is checked and zipped by
# Blender's extension builder (`blender_ext.py build`, what `blender --command extension
# build` runs), taken from the venv's bpy.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

VENV="${TESSERA_VENV:-$PWD/.venv}"
PY="$VENV/bin/python"
[[ -x "$PY" ]] || { echo "build_addon.sh: no Python at $PY (set TESSERA_VENV)" >&2; exit 1; }

if [[ -n "${TESSERA_WHEEL:-}" ]]; then
    wheel="$TESSERA_WHEEL"
else
    wheel=$(ffi/python/build_wheel.sh | tail -n 1)
fi
[[ -f "$wheel" ]] || { echo "build_addon.sh: no wheel at '$wheel'" >&2; exit 1; }

out=target/addon
stage="$out/stage/tessera"
rm -rf "$out/stage"
mkdir -p "$stage/wheels"
cp blender_addon/*.py blender_addon/blender_manifest.toml "$stage/"
cp "$wheel" "$stage/wheels/"

# The Explore panel runs `tessera.explore`, which needs optuna (and cmaes for CMA-ES):
# bundle their wheels for Blender's Python (3.11) and the kernel wheel's platform. numpy is
# Blender's own; scipy (quasi-random samplers) and matplotlib (plots) are not bundled: the
# panel names them when a study needs them. Downloads go through pip's cache.
case "$(basename "$wheel")" in
    *linux*x86_64*) platforms=(manylinux_2_28_x86_64 manylinux_2_17_x86_64 manylinux2014_x86_64) ;;
    *linux*aarch64*) platforms=(manylinux_2_28_aarch64 manylinux_2_17_aarch64 manylinux2014_aarch64) ;;
    *) platforms=() ;;
esac
if [[ ${#platforms[@]} -gt 0 ]]; then
    args=()
    for p in "${platforms[@]}"; do args+=(--platform "$p"); done
    "$PY" -m pip download --quiet --disable-pip-version-check --only-binary=:all: --dest "$stage/wheels" \
        --python-version 3.11 --implementation cp "${args[@]}" "optuna>=4.5,<5" "cmaes>=0.11" >&2 ||
        { echo "build_addon.sh: could not download optuna's wheels for the Explore panel (offline?)" >&2; exit 1; }
    rm -f "$stage"/wheels/numpy-*.whl
else
    echo "build_addon.sh: no Explore dependencies for $(basename "$wheel") (linux only): the panel will say so" >&2
fi

# Version and platform come from the wheel (tessera-<version>-<py>-<abi>-<platform>.whl).
version=$("$PY" - "$stage" "$(basename "$wheel")" <<'PY'
import re
import sys
from pathlib import Path

stage, wheel = Path(sys.argv[1]), sys.argv[2]
parts = wheel[: -len(".whl")].split("-")
version, platform_tag = parts[1], parts[-1]
platforms = []
for tag in platform_tag.split("."):
    if "linux" in tag and "x86_64" in tag:
        platforms.append("linux-x64")
    elif "linux" in tag and "aarch64" in tag:
        platforms.append("linux-arm64")
    elif tag.startswith("macosx") and "arm64" in tag:
        platforms.append("macos-arm64")
    elif tag.startswith("macosx") and "x86_64" in tag:
        platforms.append("macos-x64")
    elif tag == "win_amd64":
        platforms.append("windows-x64")
    elif tag == "win_arm64":
        platforms.append("windows-arm64")
if not platforms:
    sys.exit(f"build_addon.sh: unknown wheel platform '{platform_tag}'")
manifest = stage / "blender_manifest.toml"
text = manifest.read_text()
blender_version = re.sub(r"[^0-9.]", "", version.split("+")[0]) or "0.1.0"
text = re.sub(r'(?m)^version = ".*"$', f'version = "{blender_version}"', text)
text = re.sub(r"(?m)^platforms = \[.*\]$", "platforms = [" + ", ".join(f'"{p}"' for p in sorted(set(platforms))) + "]", text)
wheels = sorted(p.name for p in (stage / "wheels").glob("*.whl"))
text = re.sub(r"(?m)^wheels = \[.*\]$", "wheels = [" + ", ".join(f'"./wheels/{w}"' for w in wheels) + "]", text)
manifest.write_text(text)
print(blender_version)
PY
)

builder=$("$PY" - <<'PY'
import importlib.util
from pathlib import Path

spec = importlib.util.find_spec("bpy")
root = Path(spec.submodule_search_locations[0])
found = sorted(root.glob("*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))
print(found[-1] if found else "")
PY
)
[[ -n "$builder" ]] || { echo "build_addon.sh: Blender's extension builder (bpy) not found in $VENV" >&2; exit 1; }

zip="$out/tessera-$version.zip"
rm -f "$zip"
"$PY" "$builder" build --source-dir "$stage" --output-filepath "$zip" >&2
echo "$PWD/$zip"
