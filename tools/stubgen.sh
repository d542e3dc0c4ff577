#!/usr/bin/env bash
# Regenerate python/hybridreg/_core.pyi from the built module (tests/test_crossings.py
# checks that the checked-in stub equals a fresh one).
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-.venv/bin/python}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
"$PYTHON" -m pybind11_stubgen hybridreg._core -o "$out" --numpy-array-remove-parameters
cp "$out/hybridreg/_core/__init__.pyi" python/hybridreg/_core.pyi
