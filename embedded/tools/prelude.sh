# Sourced by embedded/build.sh, check.sh and bench.sh.  Sets $tools (this
# folder) and $py, the Python that runs emb.py: $PYTHON, else the repository's
# .venv, else python3 (it needs the aiactl package).
tools="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$tools/../.." && pwd)"
py="${PYTHON:-}"
if [ -z "$py" ]; then
    if [ -x "$root/.venv/bin/python" ]; then py="$root/.venv/bin/python"; else py=python3; fi
fi
