#!/usr/bin/env bash
# Regenerates python/locotest/_core.pyi from the built extension (run after changing bindings/).
set -euo pipefail
cd "$(dirname "$0")/.."
out=$(mktemp -d)
.venv/bin/pybind11-stubgen locotest._core -o "$out" >/dev/null
cp "$out/locotest/_core.pyi" python/locotest/_core.pyi
rm -rf "$out"
