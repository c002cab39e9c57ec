# shellcheck shell=bash
# Blender: build the extension zip (scripts/build_addon.sh: the wheel, bundled), install it
# with Blender's own operator into a scratch BLENDER_USER_RESOURCES and drive it through its
# operators and properties (tests/blender, bpy 5.0.1 as a module from the shared venv).
# Cost: the wheel build (shared with the python section's; ~1.5 min warm on 2 busy cores)
# plus ~10 s of tests.

section_blender() {
    need_cargo
    ensure_venv
    say "scripts/build_addon.sh"
    local zip
    if ! zip=$(TESSERA_VENV="$VENV" scripts/build_addon.sh | tail -n 1); then
        echo "blender: 0 passed, 1 failed (scripts/build_addon.sh)"
        return 1
    fi
    # The add-on must run on the wheel bundled in its zip, not on a `tessera` that the python
    # section installed into the same venv (it comes first on sys.path).
    "$VENV/bin/python" -m pip uninstall --quiet --yes tessera >/dev/null 2>&1 || true
    say "pytest tests/blender ($zip)"
    local log status=0
    log=$(mktemp)
    TESSERA_ADDON_ZIP="$zip" BLENDER_USER_RESOURCES="$(mktemp -d)" \
        "$VENV/bin/python" -m pytest -p no:cacheprovider -q -rfE tests/blender 2>&1 | tee "$log" || status=$?
    # pytest's summary line: "N failed, N passed, N errors in 12.3s" (any order, any subset).
    local counts passed failed
    counts=$(grep -E '[0-9]+ (passed|failed|errors?)' "$log" | tail -n 1 |
        awk '{ for (i = 2; i <= NF; i++) { if ($i ~ /^passed/) p += $(i - 1); if ($i ~ /^(failed|error)/) f += $(i - 1) } }
             END { printf "%d %d", p, f }')
    read -r passed failed <<<"${counts:-0 0}"
    if [[ $status -ne 0 && $failed -eq 0 ]]; then
        failed=1 # pytest itself failed (build, install, collection): count it
    fi
    rm -f "$log"
    echo "blender: ${passed} passed, ${failed} failed"
    return "$status"
}

SECTIONS+=(blender)
