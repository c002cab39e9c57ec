#!/usr/bin/env bash
# Run every Tessera test: `scripts/test.sh` (all sections) or `scripts/test.sh rust benches`.
#
# Each section installs what it needs and is safe to re-run. The core sections are below;
# every front end (Python, Blender, FreeCAD, USD, C++...) adds its own in a file
# `scripts/sections/NN-<name>.sh` that defines `section_<name>` and runs `SECTIONS+=(<name>)`;
# files are sourced in name order, so NN orders the sections.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

SECTIONS=(lint rust benches fuzz)

say() { printf '\n==> %s\n' "$*"; }

need_cargo() {
    if ! command -v cargo >/dev/null 2>&1; then
        echo "cargo not found: install Rust from https://rustup.rs (rust-version in Cargo.toml)" >&2
        exit 1
    fi
}

# Formatting, lints and the module graph: `cargo fmt --check`, clippy with warnings as
# errors on every target (and once more with the `usd` feature, whose stage encoder only
# compiles with it), and scripts/module_graph.py (the kernel's modules depend on each other
# without a cycle, per stage and per file).
section_lint() {
    need_cargo
    local failed=0 checks=0
    if ! cargo clippy --version >/dev/null 2>&1 || ! cargo fmt --version >/dev/null 2>&1; then
        say "rustup component add clippy rustfmt"
        rustup component add clippy rustfmt
    fi
    say "cargo fmt --all --check"
    checks=$((checks + 1))
    cargo fmt --all --check || failed=$((failed + 1))
    say "cargo clippy --workspace --all-targets -- -D warnings"
    checks=$((checks + 1))
    cargo clippy --workspace --all-targets -- -D warnings || failed=$((failed + 1))
    say "cargo clippy (usd feature) -- -D warnings"
    checks=$((checks + 1))
    cargo clippy -p tessera-core -p tessera-python --features tessera-core/usd --ignore-rust-version \
        --all-targets -- -D warnings || failed=$((failed + 1))
    local level
    for level in stage module; do
        say "scripts/module_graph.py --level $level"
        checks=$((checks + 1))
        python3 scripts/module_graph.py --level "$level" || failed=$((failed + 1))
    done
    echo "lint: $((checks - failed)) passed, ${failed} failed"
    [[ $failed -eq 0 ]]
}

# `apt_need CMD PACKAGE`: install the Debian package PACKAGE unless CMD is on the PATH.
apt_need() {
    if ! command -v "$1" >/dev/null 2>&1; then
        say "apt-get install $2"
        local sudo=()
        [[ $(id -u) -eq 0 ]] || sudo=(sudo)
        "${sudo[@]}" apt-get update -qq
        DEBIAN_FRONTEND=noninteractive "${sudo[@]}" apt-get install -y -qq --no-install-recommends "$2"
    fi
}

# Debian's voro++ CLI: the independent oracle of core/tests/voronoi3d.rs (cell volumes and
# neighbours of random points) and the speed peer of scripts/bench_voropp.sh.
need_voropp() {
    apt_need voro++ voro++
}

section_rust() {
    need_cargo
    need_voropp
    say "cargo test --release --workspace"
    local log
    log=$(mktemp)
    cargo test --release --workspace 2>&1 | tee "$log"
    # One closing line over every test binary (cargo's last line is the empty doc-test run).
    awk '/^test result:/ { p += $4; f += $6; i += $8 } END { printf "rust: %d passed, %d failed, %d skipped\n", p, f, i }' "$log"
    rm -f "$log"
}

# Benchmarks are compiled, not run (numbers come from `cargo bench`, never from tests).
section_benches() {
    need_cargo
    say "cargo bench --workspace --no-run"
    local log
    log=$(mktemp)
    cargo bench --workspace --no-run 2>&1 | tee "$log"
    # One "Executable" line per benchmark target compiled.
    echo "benches: $(grep -c 'Executable benches/' "$log") passed, 0 failed (compiled, not run)"
    rm -f "$log"
}

# The fuzz targets (a workspace of their own) must keep compiling; running them is manual:
# `cargo +nightly fuzz run loft_invariants` in fuzz/.
section_fuzz() {
    need_cargo
    if [[ ! -f fuzz/Cargo.toml ]]; then
        say "fuzz: no fuzz/Cargo.toml, skipped"
        return
    fi
    say "cargo build --release --manifest-path fuzz/Cargo.toml"
    cargo build --release --manifest-path fuzz/Cargo.toml
    echo "fuzz: $(grep -c '^\[\[bin\]\]' fuzz/Cargo.toml) passed, 0 failed (targets compiled, not run)"
}

for file in scripts/sections/*.sh; do
    [[ -e "$file" ]] || continue
    # shellcheck source=/dev/null
    source "$file"
done

main() {
    local selected=("$@")
    if [[ ${#selected[@]} -eq 0 ]]; then
        selected=("${SECTIONS[@]}")
    fi
    for name in "${selected[@]}"; do
        if ! declare -F "section_${name}" >/dev/null; then
            echo "unknown section '${name}' (known: ${SECTIONS[*]})" >&2
            exit 2
        fi
    done
    for name in "${selected[@]}"; do
        "section_${name}"
    done
    say "all tests passed (${selected[*]})"
}

main "$@"
