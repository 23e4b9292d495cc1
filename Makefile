# Everything installs into .venv on first use; only a Python 3.10+ is needed.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install test test-slow demo bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	# the CPU build of torch first: an unpinned torch would pull several GB of CUDA wheels
	$(BIN)/pip install --quiet torch==2.13.0
	$(BIN)/pip install --quiet -e '.[dev]'
	touch $(STAMP)

install: $(STAMP)

test: $(STAMP)
	$(BIN)/python -m pytest -q

test-slow: $(STAMP)
	$(BIN)/python -m pytest -q -m slow

demo: $(STAMP)
	$(BIN)/wormopt oracle hydra.run.dir=runs/demo/oracle
	$(BIN)/wormopt oracle mask=center2 hydra.run.dir=runs/demo/oracle-center2
	$(BIN)/wormopt oracle mask=center3 hydra.run.dir=runs/demo/oracle-center3
	$(BIN)/wormopt oracle mask=center5 hydra.run.dir=runs/demo/oracle-center5
	$(BIN)/wormopt simulate config=XXXXXXXXXXX hydra.run.dir=runs/demo/full-activation

bench: $(STAMP)
	$(BIN)/python bench/bench_oracle.py

clean:
	rm -rf $(VENV) .pytest_cache
