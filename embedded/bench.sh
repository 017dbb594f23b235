#!/usr/bin/env bash
# embedded/bench.sh [--build-dir DIR] [--no-build] [-v]: see embedded/tools/emb.py ("emb.py bench").
# Uses $PYTHON, else the repository's .venv, else python3 (it needs the aiactl package).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"
py="${PYTHON:-}"
if [ -z "$py" ]; then
    if [ -x "$root/.venv/bin/python" ]; then py="$root/.venv/bin/python"; else py=python3; fi
fi
exec "$py" "$here/tools/emb.py" bench "$@"
