# Quick start: `make demo` and `make test`. Both create .venv (Python 3.11) when missing.
PYTHON ?= python3.11
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: demo test lint bench clean chromium postgresql

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

# The mission service with a live mission on 2 stub vehicles; prints the dashboard URL and
# the token; Ctrl-C stops it all.
demo: $(STAMP)
	$(BIN)/swarm-isac serve --demo --data-dir runs/demo-service

test: $(STAMP) chromium postgresql
	$(BIN)/python -m pytest

# The dashboard's browser test drives /usr/bin/chromium (Debian's package). Where it cannot
# be installed that test fails and says so.
chromium:
	@test -x /usr/bin/chromium || (command -v apt-get >/dev/null \
	  && apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null) \
	  || echo "make: could not install chromium; the dashboard browser test will fail" >&2

# The service's PostgreSQL test starts a throwaway server from Debian's postgresql package.
postgresql:
	@ls /usr/lib/postgresql/*/bin/initdb >/dev/null 2>&1 || command -v initdb >/dev/null \
	  || (command -v apt-get >/dev/null && apt-get update -qq \
	  && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq postgresql >/dev/null) \
	  || echo "make: could not install postgresql; the PostgreSQL test will fail" >&2

lint: $(STAMP)
	$(BIN)/ruff check .

bench: $(STAMP)
	$(BIN)/python benchmarks/env_step.py

clean:
	rm -rf runs .pytest_cache .ruff_cache
