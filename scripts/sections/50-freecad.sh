# shellcheck shell=bash
# FreeCAD: install FreeCAD 0.20 (Debian's freecad-python3, FreeCADCmd on the system Python
# 3.11) if it is missing, build the workbench folder (scripts/build_freecad_wb.sh: freecad_wb/
# with the `tessera` wheel unpacked into lib/) and run tests/freecad in a real freecadcmd with
# a scratch HOME, then the GUI part (tests/freecad/test_gui.py) in the real FreeCAD GUI on
# a virtual X server (Xvfb). Cost: the wheel build (shared with the python section's) plus ~3 minutes.

section_freecad() {
    need_cargo
    need_ccx
    apt_need freecadcmd freecad-python3
    # The GUI part renders the 3D view to images (the colours a user sees): a virtual X server.
    apt_need xvfb-run xvfb
    apt_need xauth xauth
    ensure_venv
    say "scripts/build_freecad_wb.sh"
    local mod
    mod=$(TESSERA_VENV="$VENV" scripts/build_freecad_wb.sh | tail -n 1)
    say "freecadcmd tests/freecad/test_workbench.py -M $mod"
    local log status=0 home
    log=$(mktemp)
    home=$(mktemp -d)
    # FreeCAD's FEM mesher runs a gmsh executable: one made from the venv's gmsh module.
    printf '#!%s\nimport sys\nimport gmsh\ngmsh.initialize(sys.argv, run=True)\ngmsh.finalize()\n' \
        "$VENV/bin/python" >"$home/gmsh"
    chmod +x "$home/gmsh"
    HOME="$home" TESSERA_GMSH="$home/gmsh" freecadcmd tests/freecad/test_workbench.py -M "$mod" 2>&1 | tee "$log" || status=$?
    local passed=0 failed=0
    _freecad_count freecad "$log"

    # The GUI part (workbench, toolbar, commands, view providers, the rendered 3D view) in the
    # real FreeCAD GUI on a virtual X server (Xvfb: offscreen Qt cannot render the 3D view),
    # with a user.cfg that autoloads the workbench and skips the Start page.
    say "freecad tests/freecad/test_gui.py (xvfb-run)"
    cat >"$home/user.cfg" <<'XML'
<?xml version="1.0" encoding="UTF-8" standalone="no" ?>
<FCParameters>
  <FCParamGroup Name="Root">
    <FCParamGroup Name="BaseApp">
      <FCParamGroup Name="Preferences">
        <FCParamGroup Name="General">
          <FCText Name="AutoloadModule">TesseraWorkbench</FCText>
        </FCParamGroup>
        <FCParamGroup Name="Mod">
          <FCParamGroup Name="Start">
            <FCBool Name="ShowOnStartup" Value="0"/>
          </FCParamGroup>
        </FCParamGroup>
      </FCParamGroup>
    </FCParamGroup>
  </FCParamGroup>
</FCParameters>
XML
    # Installed as a user would: copied into the user's Mod folder, no -M.
    mkdir -p "$home/.local/share/FreeCAD/Mod"
    cp -r "$mod" "$home/.local/share/FreeCAD/Mod/Tessera"
    local gui_log="$home/gui.out"
    HOME="$home" TESSERA_TEST_OUT="$gui_log" timeout 600 \
        xvfb-run -a -s "-screen 0 1280x1024x24" freecad -u "$home/user.cfg" tests/freecad/test_gui.py \
        >/dev/null 2>&1 || status=$?
    touch "$gui_log"
    cat "$gui_log"
    _freecad_count freecad-gui "$gui_log"
    rm -rf "$log" "$home"
    echo "freecad: ${passed} passed, ${failed} failed"
    return "$status"
}

# Add the counts of the closing line `<label>: N passed, N failed` of log $2 to `passed` and
# `failed` (the caller's locals); no closing line (the program crashed) counts one failure.
_freecad_count() {
    local label=$1 log=$2 line p f
    line=$(grep -aE "^$label: [0-9]+ passed, [0-9]+ failed" "$log" | tail -n 1 || true)
    if [[ -z "$line" ]]; then
        failed=$((failed + 1))
        status=1
        return
    fi
    read -r p f < <(sed -E "s/^$label: ([0-9]+) passed, ([0-9]+) failed.*/\1 \2/" <<<"$line")
    passed=$((passed + p))
    failed=$((failed + f))
    [[ $f -eq 0 ]] || status=1
}

SECTIONS+=(freecad)
