# buv: the two commands a fresh machine needs are `make train` and `make test`.
PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: setup train test lint bench clean

# Creates .venv only if it is missing, then installs the pinned stack and buv (editable).
setup: $(STAMP)

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[dev]"
	@touch $(STAMP)

train: setup
	$(PY) -m buv.train $(ARGS)

test: setup
	$(PY) -m pytest -q $(ARGS)

lint: setup
	$(PY) -m ruff check .

bench: setup
	$(PY) -m buv.bench env $(ARGS)

clean:
	rm -rf .pytest_cache .ruff_cache .hypothesis
