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
text = re.sub(r"(?m)^wheels = \[.*\]$", f'wheels = ["./wheels/{wheel}"]', text)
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
