#!/usr/bin/env bash
# Install everything the tests need (Chromium from Debian where missing, the project
# with its test extra in ./.venv) and run the whole suite: lint, then pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v chromium >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ]; then SUDO=""; else SUDO="sudo"; fi
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq chromium >/dev/null
fi
PY=${PYTHON:-python3}
[ -x .venv/bin/python ] || "$PY" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q -e ".[test]"
# numba's cache is kept valid, not deleted: tests/conftest.py keys it by core/'s sources
# (tools/numba_cache.py), so a run after an unrelated change compiles nothing
.venv/bin/ruff check .
.venv/bin/python -m pytest "$@"
