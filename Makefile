# buv: the two commands a fresh machine needs are `make train` and `make test`.
PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: setup constraints train test lint bench clean

# The extras the tests exercise (the [ray] one needs its own environment: see pyproject.toml).
EXTRAS := dev,export,video,optuna,bench

# Creates .venv only if it is missing, then installs buv (editable, with the console scripts) and
# its stack at the exact versions of constraints.txt.
setup: $(STAMP)

$(STAMP): pyproject.toml constraints.txt
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -c constraints.txt -e ".[$(EXTRAS)]"
	@touch $(STAMP)

# Re-pins constraints.txt to what a `make setup` .venv holds (after a dependency changed:
# rm -rf .venv, relax the pin, make setup, make constraints).
constraints: setup
	@{ head -2 constraints.txt; $(PY) -m pip freeze --exclude-editable | grep -v '^pip=='; } > constraints.txt.new
	@mv constraints.txt.new constraints.txt

train: setup
	$(PY) -m buv.train $(ARGS)

test: setup
	$(PY) -m pytest -q $(ARGS)

lint: setup
	$(PY) -m ruff check .

bench: setup
	$(PY) -m buv.bench env $(ARGS)
	$(PY) -m buv.bench train

clean:
	rm -rf .pytest_cache .ruff_cache .hypothesis
