#!/usr/bin/env bash
# Build the `tessera` wheel (abi3, CPython >= 3.11) into target/wheels/ and print its
# absolute path on the last line of stdout (build output goes to stderr).
#
#   wheel=$(ffi/python/build_wheel.sh | tail -n1)
#
# Uses maturin from $TESSERA_VENV (default: .venv of the repository), else from PATH.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$root"
venv="${TESSERA_VENV:-$root/.venv}"
maturin="$venv/bin/maturin"
[[ -x "$maturin" ]] || maturin="$(command -v maturin)" || {
    echo "maturin not found: run scripts/test.sh python (creates .venv) or pip install maturin" >&2
    exit 1
}
python="$venv/bin/python"
[[ -x "$python" ]] || python="$(command -v python3)"
out="$root/target/wheels"
mkdir -p "$out"
version=$(sed -n 's/^version = "\(.*\)"/\1/p' Cargo.toml | head -n1)
# Remove older wheels of this version so the path printed is the one just built.
rm -f "$out"/tessera-"$version"-*.whl
# The `usd` feature (USD export) needs openusd, which declares rust-version 1.96; it builds
# and passes its tests on 1.95, hence --ignore-rust-version.
"$maturin" build --release --manifest-path ffi/python/Cargo.toml --interpreter "$python" \
    --features usd --ignore-rust-version --out "$out" >&2
wheel=$(ls -t "$out"/tessera-"$version"-*.whl | head -n1)
echo "$wheel"
