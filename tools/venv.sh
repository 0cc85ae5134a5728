#!/usr/bin/env bash
# Create or refresh a virtual environment from a pinned requirements file.
#
#   tools/venv.sh VENV_DIR REQUIREMENTS MAJOR.MINOR [CANDIDATE_PYTHON ...]
#
# Prints the path of the venv's python on the last line of stdout when the venv is ready.
# Exit status: 0 ready, 3 no Python MAJOR.MINOR found among the candidates, other values on failure.
#
# The venv is recreated only when its interpreter is missing or not MAJOR.MINOR. When the requirements
# file changed (its sha256 differs from the stamp file), the pinned packages are pip-installed into the
# existing venv, which is quick when they are already there, so an existing hand-made venv is reused.
set -u

venv=$1
req=$2
want=$3
shift 3

is_version() {  # is_version PYTHON MAJOR.MINOR
    local v
    v=$("$1" -c 'import sys; print("%d.%d" % sys.version_info[:2])' 2>/dev/null) || return 1
    [ "$v" = "$2" ]
}

stamp="$venv/.requirements.sha256"
hash=$(sha256sum "$req" | cut -d' ' -f1)

if ! is_version "$venv/bin/python" "$want"; then
    py=""
    for cand in "$@"; do
        # Expand ~ and globs in candidates such as ~/.pyenv/versions/3.13*/bin/python3.13.
        for c in $(eval echo "$cand" 2>/dev/null); do
            if [ -x "$c" ] || command -v "$c" >/dev/null 2>&1; then
                if is_version "$c" "$want"; then py=$c; break 2; fi
            fi
        done
    done
    if [ -z "$py" ]; then
        echo "venv.sh: no working Python $want found (tried: $*)" >&2
        exit 3
    fi
    echo "venv.sh: creating $venv with $py ($("$py" --version 2>&1))" >&2
    rm -rf "$venv"
    "$py" -m venv "$venv" || exit 1
    rm -f "$stamp"
fi

if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$hash" ]; then
    echo "venv.sh: installing pinned packages from $req into $venv (this downloads bpy once, ~400 MB)" >&2
    start=$(date +%s)
    "$venv/bin/python" -m pip install --quiet -r "$req" >&2 || exit 1
    echo "$hash" > "$stamp"
    echo "venv.sh: $venv ready in $(( $(date +%s) - start )) s" >&2
fi

echo "$venv/bin/python"
