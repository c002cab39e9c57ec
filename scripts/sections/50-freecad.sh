# shellcheck shell=bash
# FreeCAD: install FreeCAD 0.20 (Debian's freecad-python3, FreeCADCmd on the system Python
# 3.11) if it is missing, build the workbench folder (scripts/build_freecad_wb.sh: freecad_wb/
# with the `tessera` wheel unpacked into lib/) and run tests/freecad in a real freecadcmd with
# a scratch HOME. Cost: the wheel build (shared with the python section's) plus ~2 minutes.

section_freecad() {
    need_cargo
    if ! command -v freecadcmd >/dev/null 2>&1; then
        say "apt-get install freecad-python3"
        local sudo=()
        [[ $(id -u) -eq 0 ]] || sudo=(sudo)
        "${sudo[@]}" apt-get update -qq
        DEBIAN_FRONTEND=noninteractive "${sudo[@]}" apt-get install -y -qq --no-install-recommends freecad-python3
    fi
    ensure_venv
    say "scripts/build_freecad_wb.sh"
    local mod
    mod=$(TESSERA_VENV="$VENV" scripts/build_freecad_wb.sh | tail -n 1)
    say "freecadcmd tests/freecad/test_workbench.py -M $mod"
    local log status=0 home
    log=$(mktemp)
    home=$(mktemp -d)
    HOME="$home" freecadcmd tests/freecad/test_workbench.py -M "$mod" 2>&1 | tee "$log" || status=$?
    local line passed=0 failed=0
    line=$(grep -aE '^freecad: [0-9]+ passed, [0-9]+ failed' "$log" | tail -n 1 || true)
    if [[ -n "$line" ]]; then
        read -r passed failed < <(sed -E 's/^freecad: ([0-9]+) passed, ([0-9]+) failed.*/\1 \2/' <<<"$line")
    fi
    if [[ -z "$line" || $failed -gt 0 ]]; then
        status=1
        [[ -n "$line" ]] || failed=1 # freecadcmd died before the summary (crash): count it
    fi
    rm -rf "$log" "$home"
    echo "freecad: ${passed} passed, ${failed} failed"
    return "$status"
}

SECTIONS+=(freecad)
