#!/usr/bin/env bash
# Build Tessera (release) and write the demo assembly: `scripts/demo.sh [-o DIR]`
# (default out/demo): hex-quad-hex, 3x3 grid, as OBJ, STL, PLY, 3MF and report.json.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

if ! command -v cargo >/dev/null 2>&1; then
    echo "cargo not found: install Rust from https://rustup.rs (rust-version in Cargo.toml)" >&2
    exit 1
fi

cargo build --release -p tessera-core --bin tessera
cargo run --quiet --release -p tessera-core --bin tessera -- demo "$@"
