#!/usr/bin/env bash
# Build Tessera (release, with USD export) and write the demo assembly: `scripts/demo.sh [-o DIR]`
# (default out/demo): hex-quad-hex, 3x3 grid, as OBJ, STL, PLY, 3MF, USDA, USDC and report.json.
#
# USD export uses the `openusd` crate, which declares rust-version 1.96; it builds and is
# tested on 1.95, hence --ignore-rust-version (see docs/usd.md).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

if ! command -v cargo >/dev/null 2>&1; then
    echo "cargo not found: install Rust from https://rustup.rs (rust-version in Cargo.toml)" >&2
    exit 1
fi

flags=(--release -p tessera-core --features usd --ignore-rust-version --bin tessera)
cargo build "${flags[@]}"
cargo run --quiet "${flags[@]}" -- demo "$@"
