#!/usr/bin/env bash
# Sets up .venv (scripts/setup.sh), then lints, checks formatting and runs the tests,
# one pytest-xdist worker per core (the slow tests first: tests/conftest.py).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/ruff check .
.venv/bin/ruff format --check .
.venv/bin/python -m pytest -q -n auto --dist worksteal "$@"
