# shellcheck shell=bash
# The `tessera` Python module: build the abi3 wheel with maturin, install it into the shared
# venv, run tests/python with pytest (usd-core for the USD tests; gmsh, meshio and Debian's
# calculix-ccx for the FEM tests). Cost on 2 cores: ~1 min to
# build the wheel from a warm target/ (~8 min cold: the `usd` feature compiles openusd),
# ~20 s of tests.

SECTIONS+=(python)

# CalculiX, the solver of `tessera.fem` (tests/python/test_fem.py runs it for real).
need_ccx() {
    apt_need ccx calculix-ccx
}

section_python() {
    need_cargo
    need_ccx
    ensure_venv
    say "build the tessera wheel (ffi/python/build_wheel.sh)"
    local wheel
    wheel=$(TESSERA_VENV="$VENV" ffi/python/build_wheel.sh | tail -n1)
    say "pip install --force-reinstall $wheel"
    "$VENV/bin/python" -m pip install --quiet --no-deps --force-reinstall "$wheel"
    say "pytest tests/python"
    local log status=0
    log=$(mktemp)
    # Run from the tests' folder so that `import tessera` finds the installed wheel, not a source tree.
    (cd tests/python && "$VENV/bin/python" -m pytest -p no:cacheprovider -q .) 2>&1 | tee "$log" || status=$?
    local passed failed
    passed=$(grep -Eo '[0-9]+ passed' "$log" | tail -n1 | grep -Eo '[0-9]+' || echo 0)
    failed=$({ grep -Eo '[0-9]+ (failed|errors?)' "$log" || true; } | awk '{ s += $1 } END { print s + 0 }')
    rm -f "$log"
    echo "python: ${passed} passed, ${failed} failed"
    if [[ $status -ne 0 && $failed -eq 0 ]]; then
        echo "python: pytest exited with $status" >&2
    fi
    return "$status"
}
