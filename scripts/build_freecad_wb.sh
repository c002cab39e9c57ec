#!/usr/bin/env bash
# Build the FreeCAD workbench folder target/freecad/Mod/Tessera: freecad_wb/ with the
# `tessera` module of the wheel unpacked into its lib/ (FreeCAD 0.20+ runs CPython >= 3.11,
# which the abi3 wheel targets). Prints the folder's path on its last line.
#
# Install: copy (or symlink) that folder to FreeCAD's Mod directory, e.g.
#   cp -r target/freecad/Mod/Tessera ~/.local/share/FreeCAD/Mod/    (older builds: ~/.FreeCAD/Mod/)
# or run FreeCAD with `-M target/freecad/Mod/Tessera`.
#
# The wheel comes from ffi/python/build_wheel.sh, or from $TESSERA_WHEEL (already built).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

if [[ -n "${TESSERA_WHEEL:-}" ]]; then
    wheel="$TESSERA_WHEEL"
else
    wheel=$(ffi/python/build_wheel.sh | tail -n 1)
fi
[[ -f "$wheel" ]] || { echo "build_freecad_wb.sh: no wheel at '$wheel'" >&2; exit 1; }

out="$PWD/target/freecad/Mod/Tessera"
stage="$PWD/target/freecad/stage"
rm -rf "$stage"
mkdir -p "$stage/lib"
cp -r freecad_wb/. "$stage/"
find "$stage" -name __pycache__ -prune -exec rm -rf {} +
# A wheel is a zip: its `tessera/` package is all FreeCAD needs (no pip, no metadata).
python3 - "$wheel" "$stage/lib" <<'PY'
import sys
import zipfile

wheel, lib = sys.argv[1], sys.argv[2]
with zipfile.ZipFile(wheel) as z:
    members = [m for m in z.namelist() if m.startswith("tessera/")]
    if not any(m.endswith((".so", ".pyd")) for m in members):
        sys.exit(f"build_freecad_wb.sh: {wheel} holds no compiled tessera module")
    z.extractall(lib, members)
PY
rm -rf "$out"
mkdir -p "$(dirname "$out")"
mv "$stage" "$out"
echo "$out"
