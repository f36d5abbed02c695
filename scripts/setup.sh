#!/usr/bin/env bash
# Create (or refresh) the project-local virtual environment .venv with the pinned dependencies
# and the package installed in editable mode. Safe to run again; quiet when nothing changed.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}

pip_quiet() {  # pip, without this machine's harmless "Location ... is ignored" warnings; fails if pip fails
  local out rc=0
  out=$(.venv/bin/python -m pip --disable-pip-version-check "$@" 2>&1) || rc=$?
  printf '%s\n' "$out" | grep -v "is ignored: it is neither" | grep -v '^$' || true
  return $rc
}

if [ ! -x .venv/bin/python ]; then
  echo "setting up .venv (first run takes a minute)..." >&2
  "$PY" -m venv .venv
fi
stamp=.venv/.requirements.sha
want=$(cat requirements.txt setup.py | sha256sum | cut -d' ' -f1)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  pip_quiet install --quiet -r requirements.txt
  pip_quiet install --quiet --no-deps --no-build-isolation -e .
  echo "$want" > "$stamp"
fi
