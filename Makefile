# The two commands a newcomer needs:  make run  (start the console)  and  make test.
# Each builds .venv on first use, so a fresh machine needs nothing else.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
HOST   ?= 127.0.0.1
PORT   ?= 8000
DATA   ?= rehab-data
# hypothesis profile (tests/conftest.py): dev = random examples; .ci/run sets ci (fixed)
HYPOTHESIS_PROFILE ?= dev

.PHONY: run test lint bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

run: $(STAMP)
	$(VENV)/bin/rehab-console serve --host $(HOST) --port $(PORT) --data-dir $(DATA)

test: $(STAMP) lint
	$(PY) -m tests.warm  # compile numba's cache once: the validator and a simulated run (tests/warm.py)
	HYPOTHESIS_PROFILE=$(HYPOTHESIS_PROFILE) $(PY) -m pytest -n 2 --dist loadgroup -q --durations=25

lint: $(STAMP)
	$(VENV)/bin/ruff check robot app tests bench

bench: $(STAMP)
	$(PY) -m bench

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache .hypothesis
