#!/usr/bin/env bash
# embedded/build.sh [--build-dir DIR] [--no-build] [-v]: see embedded/tools/emb.py ("emb.py build").
# Uses $PYTHON, else the repository's .venv, else python3 (it needs the aiactl package).
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/tools/prelude.sh"
exec "$py" "$tools/emb.py" build "$@"
