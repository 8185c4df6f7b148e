#!/usr/bin/env bash
# Regenerates python/locotest/_core.pyi (and _testing.pyi, when built) from the built extensions (run after
# changing bindings/).
set -euo pipefail
cd "$(dirname "$0")/.."
out=$(mktemp -d)
for module in _core _testing; do
  if [ "$module" = _testing ] && ! .venv/bin/python -c "import locotest._testing" 2>/dev/null; then continue; fi
  .venv/bin/pybind11-stubgen "locotest.$module" -o "$out" >/dev/null
  cp "$out/locotest/$module.pyi" "python/locotest/$module.pyi"
done
rm -rf "$out"
