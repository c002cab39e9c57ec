# shellcheck shell=bash
# USD export: the release CLI built with the `usd` feature (openusd declares rust-version
# 1.96, hence --ignore-rust-version on older toolchains), its Rust unit tests, then
# tests/usd with Pixar's USD (usd-core) and Blender's importer (bpy) from the shared venv.
# Cost on 2 cores: ~3 min to compile openusd once, ~1 min of tests.

USD_CARGO_FLAGS=(--release -p tessera-core --features usd --ignore-rust-version)

section_usd() {
    need_cargo
    say "cargo build ${USD_CARGO_FLAGS[*]} --bin tessera"
    cargo build "${USD_CARGO_FLAGS[@]}" --bin tessera
    say "cargo test ${USD_CARGO_FLAGS[*]} --lib -- export::usd tiles::scene"
    local log
    log=$(mktemp)
    local rust_status=0
    cargo test "${USD_CARGO_FLAGS[@]}" --lib -- export::usd tiles::scene 2>&1 | tee "$log" || rust_status=$?
    local rust_passed rust_failed
    rust_passed=$(awk '/^test result:/ { p += $4 } END { print p + 0 }' "$log")
    rust_failed=$(awk '/^test result:/ { f += $6 } END { print f + 0 }' "$log")
    if [[ $rust_status -ne 0 && $rust_failed -eq 0 ]]; then
        rust_failed=1 # the build itself failed
    fi

    ensure_venv
    say "pytest tests/usd"
    local py_status=0
    TESSERA_BIN="$PWD/target/release/tessera" "$VENV/bin/python" -m pytest tests/usd -q -rf \
        -p no:cacheprovider 2>&1 | tee "$log" || py_status=$?
    # pytest's last line: "N passed, N failed, N errors in 12.3s" (any part may be missing).
    local summary py_passed py_failed
    summary=$(tail -n 1 "$log")
    py_passed=$(grep -Eo '[0-9]+ passed' <<<"$summary" | grep -Eo '[0-9]+' || true)
    py_failed=$(grep -Eo '[0-9]+ (failed|errors?)' <<<"$summary" | grep -Eo '[0-9]+' | awk '{ s += $1 } END { print s + 0 }' || true)
    py_passed=${py_passed:-0}
    py_failed=${py_failed:-0}
    if [[ $py_status -ne 0 && $py_failed -eq 0 ]]; then
        py_failed=1 # pytest itself failed (collection error, no tests)
    fi
    rm -f "$log"
    echo "usd: $((rust_passed + py_passed)) passed, $((rust_failed + py_failed)) failed"
    [[ $rust_status -eq 0 && $py_status -eq 0 ]]
}

SECTIONS+=(usd)
