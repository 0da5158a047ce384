# The two set-up commands: `make demo` and `make test`. Both work on a fresh
# machine with only Python (>= 3.11) and make: they create .venv when it is
# missing and install what they need into it.

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-test
OUT ?= demo-output

.PHONY: demo test lint typecheck unit bench clean vendor-three browser

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $@

$(VENV)/.installed-bench: pyproject.toml $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[test,bench]'
	touch $@

demo: $(STAMP)
	$(BIN)/vrteach demo --out $(OUT)

test: lint typecheck unit

lint: $(STAMP)
	$(BIN)/ruff check vrteach tests benchmarks
	$(BIN)/ruff format --check vrteach tests benchmarks

typecheck: $(STAMP)
	$(BIN)/mypy --strict vrteach

# The workspace's browser tests need Debian's chromium: installed here when missing and
# apt-get can run as root; otherwise they are skipped, and say so (under CI=true a
# missing browser fails them instead).
browser:
	@command -v chromium > /dev/null 2>&1 || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get > /dev/null 2>&1; then \
	    echo "installing chromium for the workspace's browser tests"; \
	    { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium; } > /dev/null \
	      || echo "could not install chromium: the browser tests will be skipped"; \
	  else \
	    echo "no chromium (and no root apt-get): the workspace's browser tests will be skipped"; \
	  fi; }

unit: $(STAMP) browser
	$(BIN)/python -m pytest

bench: $(VENV)/.installed-bench
	$(BIN)/python -m benchmarks.run

# three.js for the workspace page, vendored at a pinned version (the npm registry's
# tarball; the files, their licence and SHA-256 sums are committed; nothing is fetched
# at run time). Re-run after changing THREE_VERSION.
THREE_VERSION := 0.171.0
THREE_DIR := vrteach/workspace/static/vendor/three
vendor-three:
	rm -rf .vendor-three && mkdir -p .vendor-three $(THREE_DIR)
	cd .vendor-three && npm pack --silent three@$(THREE_VERSION) > /dev/null && tar xzf three-$(THREE_VERSION).tgz
	cp .vendor-three/package/build/three.module.min.js .vendor-three/package/build/three.core.min.js \
	   .vendor-three/package/examples/jsm/controls/OrbitControls.js .vendor-three/package/LICENSE $(THREE_DIR)/
	echo $(THREE_VERSION) > $(THREE_DIR)/VERSION
	cd $(THREE_DIR) && sha256sum LICENSE OrbitControls.js VERSION three.core.min.js three.module.min.js > SHA256SUMS
	rm -rf .vendor-three

clean:
	rm -rf $(VENV) $(OUT) build dist *.egg-info .pytest_cache .mypy_cache .ruff_cache
