# The two commands of the README: `make walk` (the main job) and `make test` (the whole suite).
# Each sets everything up itself on a fresh machine (tools/bootstrap.sh) and is safe to run twice.

SOURCES := $(shell find cpp bindings python examples/engine_plugin CMakeLists.txt cmake pyproject.toml -type f 2>/dev/null)
STAMP := .venv/.locotest-installed
OUT ?= out

.PHONY: walk test install clean

walk: $(STAMP)
	.venv/bin/python examples/walk.py --out $(OUT)

test: $(STAMP)
	.venv/bin/python -m pytest -q

install: $(STAMP)

$(STAMP): $(SOURCES) tools/bootstrap.sh
	bash tools/bootstrap.sh
	touch $(STAMP)

clean:
	rm -rf build .venv $(OUT)
