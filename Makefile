# The two commands of the README: `make walk` (the main job) and `make test` (every test tier but the study's);
# `make test-all` adds the study tier (the long outcome walks, pushes, dt searches, quick report, long fuzz,
# notebooks). The tiers are the folders of tests/ (tests/conftest.py). Both run on every core (pytest-xdist)
# and print the 25 slowest tests. Each sets everything up itself on a fresh machine (tools/bootstrap.sh) and
# is safe to run twice.

SOURCES := $(shell find cpp bindings python examples/engine_plugin CMakeLists.txt cmake pyproject.toml -type f -not -path '*/__pycache__/*' 2>/dev/null)
STAMP := .venv/.locotest-installed
OUT ?= out

.PHONY: walk test test-all install clean fuzz sanitize sanitize-thread

walk: $(STAMP)
	.venv/bin/python examples/walk.py --out $(OUT)

PYTEST := .venv/bin/python -m pytest -q -n auto --durations=25

test: $(STAMP)
	$(PYTEST) -m "not study"

test-all: $(STAMP)
	$(PYTEST) -m ""

install: $(STAMP)

# 10,000 fuzz cases (mutated character and controller files, hostile API numbers) on every engine; a crash, a
# hang, an engine's internal error or an engine disagreeing with another fails it (tools/fuzz.py)
FUZZ_CASES ?= 10000
fuzz: $(STAMP)
	.venv/bin/python tools/fuzz.py --cases $(FUZZ_CASES) --out $(OUT)/fuzz

# the extension built with AddressSanitizer + UndefinedBehaviorSanitizer (ThreadSanitizer) in build/sanitize-*,
# the tests run under it on every engine; the normal install is left alone (tools/sanitize.sh). Run both before
# resolving any change to C++ (README, Tests)
sanitize: $(STAMP)
	bash tools/sanitize.sh address

sanitize-thread: $(STAMP)
	bash tools/sanitize.sh thread

$(STAMP): $(SOURCES) tools/bootstrap.sh
	bash tools/bootstrap.sh
	touch $(STAMP)

clean:
	rm -rf build .venv $(OUT)
