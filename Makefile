# Quick start: `make demo` and `make test`. Both create .venv (Python 3.11) when missing.
PYTHON ?= python3.11
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
# The tested versions of every package (pip constraints): both targets install through it.
LOCK   := requirements-lock.txt

.PHONY: demo test test-fast test-perturbed lint bench clean lock chromium postgresql

$(STAMP): pyproject.toml $(LOCK)
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet -c $(LOCK) pip
	$(BIN)/python -m pip install --quiet -c $(LOCK) -e '.[dev]'
	touch $(STAMP)

# The mission service with a live mission on 2 stub vehicles; prints the dashboard URL and
# the token; Ctrl-C stops it all.
demo: $(STAMP)
	$(BIN)/swarm-isac serve --demo --data-dir runs/demo-service

# The whole suite on 4 pytest-xdist workers (most tests wait on sockets and stub vehicles);
# the CPU-bound ones share one worker (tests/markers.py). slow and ray_cluster included; the
# 25 slowest tests are listed at the end.
XDIST := -n 4 --dist loadgroup
test: $(STAMP) chromium postgresql
	$(BIN)/python -m pytest $(XDIST) --durations=25

# The inner loop: everything but the tests marked slow (wheel, fuzzer, browser, demo,
# learning) and ray_cluster.
test-fast: $(STAMP)
	$(BIN)/python -m pytest $(XDIST) -m "not slow and not ray_cluster"

# The tests that train, under every perturbation that moves a run's last bits: OMP threads
# 1 and 2, torch threads 1 and 2, training seeds shifted by 0..4. All must pass; each run's
# measured values (record_property) land in runs/perturbed/NAME.xml.
test-perturbed: $(STAMP)
	mkdir -p runs/perturbed
	for omp in 1 2; do OMP_NUM_THREADS=$$omp $(BIN)/python -m pytest -m learning \
	  --junitxml=runs/perturbed/omp$$omp.xml || exit 1; done
	for t in 1 2; do SWARM_ISAC_TEST_TORCH_THREADS=$$t $(BIN)/python -m pytest -m learning \
	  --junitxml=runs/perturbed/torch$$t.xml || exit 1; done
	for k in 0 1 2 3 4; do SWARM_ISAC_TEST_SEED_OFFSET=$$k $(BIN)/python -m pytest -m learning \
	  --junitxml=runs/perturbed/offset$$k.xml || exit 1; done

# Refresh the lock deliberately (its own commit): resolve pyproject.toml's ranges afresh in a
# scratch venv and record what got installed.
lock:
	rm -rf .venv-lock && $(PYTHON) -m venv .venv-lock
	.venv-lock/bin/python -m pip install --quiet --upgrade pip
	.venv-lock/bin/python -m pip install --quiet -e '.[dev]'
	{ echo "# pip constraints: the versions make demo and make test install and were tested"; \
	  echo "# with. Refresh with make lock, in a commit of its own."; \
	  .venv-lock/bin/python -m pip freeze --all --exclude-editable; } > $(LOCK)
	rm -rf .venv-lock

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
