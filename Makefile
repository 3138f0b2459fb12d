# tethernet: the two commands are `make run` and `make test`.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-dev

.PHONY: install run test test-fast lint lock bench clean

HOST ?= 127.0.0.1
PORT ?= 8000

# The service, plotting and test extras, pinned by constraints.txt (make lock refreshes it).
EXTRAS := service,plot,dev

$(STAMP): pyproject.toml constraints.txt
	@$(PYTHON) -c 'import sys; sys.exit(sys.version_info < (3, 11))' || { echo "Python 3.11+ is needed (PYTHON=$(PYTHON))"; exit 1; }
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -c constraints.txt -e ".[$(EXTRAS)]"
	touch $(STAMP)

install: $(STAMP)

# The API on http://$(HOST):$(PORT) and one worker process, on SQLite files in ./data (or whatever the
# TETHERNET_* settings say). Ctrl-C stops both.
run: $(STAMP)
	$(PY) -m tethernet db upgrade
	exec $(PY) -m tethernet up --no-migrate --host $(HOST) --port $(PORT)

lint: $(STAMP)
	$(VENV)/bin/ruff check .

test: lint
	$(PY) -m pytest

# The inner loop: the tests that need no servers and no browser (not integration, not browser). They compute and
# do not wait, so they run on two processes, one per core, not the whole suite's three: 85-89 s against 98-103 s
# (two runs each, alternating, sixteenth session).
test-fast: $(STAMP)
	$(PY) -m pytest -q -n 2 -m "not integration and not browser and not slow"

# Re-resolve every dependency to its newest allowed release and pin it in constraints.txt (commit the result
# after make test passes with it).
lock: $(STAMP)
	$(PY) -m pip install --quiet uv
	$(VENV)/bin/uv pip compile pyproject.toml --extra service --extra plot --extra dev --extra bench --python-version 3.11 \
		--upgrade --annotation-style line --custom-compile-command "make lock" -o constraints.txt

bench: $(STAMP)
	$(PY) -m pip install --quiet -c constraints.txt -e ".[bench]"
	$(PY) -m bench

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .ruff_cache
