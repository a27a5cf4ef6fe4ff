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
# numba caches inlined helpers under the caller: after editing core/, stale caches lie
rm -f core/__pycache__/*.nbi core/__pycache__/*.nbc
.venv/bin/ruff check .
.venv/bin/python -m pytest "$@"
