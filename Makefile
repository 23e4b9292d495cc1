# Everything installs into .venv on first use; only a Python 3.10+ is needed.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install test lint demo reproduce codesign bench clean

SITE := $(BIN)/python -c 'import sysconfig; print(sysconfig.get_path("purelib"))'
NO_BYTECODE := '/(tests|testing/_internal)/'

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	# the CPU build of torch first: an unpinned torch would pull several GB of CUDA wheels
	$(BIN)/pip install --quiet --no-compile torch==2.13.0
	# the bytecode pip would write one file at a time, on every core: torch's (half of it) on the core pip's single
	# thread leaves idle while it installs the rest, then the rest. As pip does, files that do not compile are left
	# (torch ships a few in a newer Python's syntax); the packages' own tests are never imported and get none
	$(BIN)/python -m compileall -q -x $(NO_BYTECODE) $$($(SITE))/torch > /dev/null 2>&1 & compiling=$$!; \
		$(BIN)/pip install --quiet --no-compile -e '.[dev]'; installed=$$?; wait $$compiling; exit $$installed
	$(BIN)/python -m compileall -q -j 0 -x $(NO_BYTECODE) $$($(SITE)) > /dev/null 2>&1 || true
	touch $(STAMP)

install: $(STAMP)

test: $(STAMP)
	# numba compiles the simulator's kernels into its cache while lint runs, so the test workers load them rather
	# than each compiling its own (wormopt/simulator/precompile.py)
	$(BIN)/python -m wormopt.simulator.precompile & compiling=$$!; \
		$(MAKE) --no-print-directory lint; linted=$$?; wait $$compiling && exit $$linted
	# one worker per core (pytest-xdist): most tests are one process waiting on one core. worksteal: an idle worker
	# takes queued tests from a busy one, so a minute-long test near the end leaves no core idle (docs/benchmarks.md);
	# the slowest 15 listed, the ones to make smaller when the suite nears its 8 minutes
	$(BIN)/python -m pytest -q -n auto --dist worksteal --durations=15

# the habits that keep the code readable: lint, format check, types
lint: $(STAMP)
	$(BIN)/ruff check wormopt hydra_plugins tests bench
	$(BIN)/ruff format --check wormopt hydra_plugins tests bench
	$(BIN)/mypy

demo: $(STAMP)
	$(BIN)/wormopt oracle hydra.run.dir=runs/demo/oracle
	$(BIN)/wormopt oracle mask=center2 hydra.run.dir=runs/demo/oracle-center2
	$(BIN)/wormopt oracle mask=center3 hydra.run.dir=runs/demo/oracle-center3
	$(BIN)/wormopt oracle mask=center5 hydra.run.dir=runs/demo/oracle-center5
	$(BIN)/wormopt simulate config=XXXXXXXXXXX hydra.run.dir=runs/demo/full-activation

# The study's Tables 3 and 4 with RL, 3 seeds each, checked against the oracle and against a calibration of the
# model to the study's own numbers; done jobs are skipped, a finished calibration is kept
reproduce: $(STAMP)
	$(BIN)/wormopt sweep budget=1..10 seed=0..2 hydra.sweep.dir=runs/reproduce/table3
	$(BIN)/wormopt sweep mask=none,center2,center3,center5 seed=0..2 hydra.sweep.dir=runs/reproduce/table4
	$(BIN)/wormopt calibrate target=study hydra.run.dir=runs/reproduce/calibration
	$(BIN)/wormopt report runs/reproduce --out reports

# Co-design at N = 11, budget 5 (docs/codesign.md): placement and gait together by nested and joint under speed, by
# nested under speed - 0.05 P+ (every run beside the fixed gait's optimum), and the grid over (dphi, f) behind the
# placement map -> reports/codesign/
# not under runs/reproduce: make reproduce's report would take these runs in
CODESIGN := runs/codesign
codesign: $(STAMP)
	$(BIN)/wormopt codesign budget=5 reward=speed hydra.run.dir=$(CODESIGN)/speed-nested
	$(BIN)/wormopt codesign budget=5 reward=speed codesign.method=joint hydra.run.dir=$(CODESIGN)/speed-joint
	$(BIN)/wormopt codesign budget=5 reward=energy reward.weight=0.05 hydra.run.dir=$(CODESIGN)/energy-nested
	$(BIN)/wormopt codesign budget=5 reward=speed codesign.method=grid codesign.free=[gait.dphi,gait.f] \
		codesign.grid=[16,8] codesign.gaits=8 hydra.run.dir=$(CODESIGN)/speed-map
	$(BIN)/wormopt report $(CODESIGN) --out reports/codesign

# README.md's and docs/'s included blocks (Tables 3 and 4, the methods verdict) from the committed report files
.PHONY: readme
readme: $(STAMP)
	$(BIN)/python -m wormopt.report.readme

bench: $(STAMP)
	$(BIN)/python bench/bench_oracle.py
	$(BIN)/python bench/bench_training.py

clean:
	rm -rf $(VENV) .pytest_cache
