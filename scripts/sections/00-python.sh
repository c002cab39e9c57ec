# shellcheck shell=bash
# The Python environment shared by every front-end section: `.venv` with the packages of
# tests/requirements.txt (Blender as a module, usd-core, pytest, maturin). Sourced by
# scripts/test.sh; defines no section of its own, only `ensure_venv`.

VENV="${TESSERA_VENV:-$PWD/.venv}"

# Create .venv with Python 3.11 (bpy 5.0.1 exists only for 3.11) and install the test
# requirements; a second call with unchanged requirements does nothing.
ensure_venv() {
    local python="${TESSERA_PYTHON:-python3.11}"
    if ! command -v "$python" >/dev/null 2>&1; then
        python=python3
    fi
    if [[ ! -x "$VENV/bin/python" ]]; then
        say "creating $VENV ($("$python" --version))"
        "$python" -m venv "$VENV"
    fi
    local stamp="$VENV/.requirements.sha256"
    local want
    want=$(sha256sum tests/requirements.txt | cut -d' ' -f1)
    if [[ ! -f "$stamp" || "$(cat "$stamp")" != "$want" ]]; then
        say "pip install -r tests/requirements.txt"
        "$VENV/bin/python" -m pip install --quiet --upgrade pip
        "$VENV/bin/python" -m pip install --quiet -r tests/requirements.txt
        echo "$want" >"$stamp"
    fi
    # Blender writes its user resources (extensions, config) here, never to $HOME.
    export BLENDER_USER_RESOURCES="${BLENDER_USER_RESOURCES:-$(mktemp -d)}"
}
