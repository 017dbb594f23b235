#!/usr/bin/env bash
# embedded/check.sh [--build-dir DIR] [--no-build] [-v]: see embedded/tools/emb.py ("emb.py check").
# Uses $PYTHON, else the repository's .venv, else python3 (it needs the aiactl package).
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/tools/prelude.sh"
exec "$py" "$tools/emb.py" check "$@"
