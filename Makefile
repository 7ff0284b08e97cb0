# One command sets up and runs each job from nothing: `make demo`, `make test`.
# CONSTRAINTS pins torch to the CPU wheel on this project's machines; elsewhere
# `make test CONSTRAINTS=` lets pip choose any torch the package admits.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
CONSTRAINTS ?= constraints/cpu.txt
STAMP := $(VENV)/.installed
PYTEST_ARGS ?=

.PHONY: install demo test test-slow train promote bench clean

$(STAMP): pyproject.toml $(CONSTRAINTS)
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q $(if $(CONSTRAINTS),-c $(CONSTRAINTS)) -e '.[dev]'
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	mkdir -p out/demo
	$(VENV)/bin/cadqn mission --robots 6 --targets 15 --seed 1 --png out/demo/mission.png --json out/demo/mission.json

test: $(STAMP)
	$(PY) -m pytest -n 2 -q $(PYTEST_ARGS)

test-slow: $(STAMP)
	$(PY) -m pytest -q -m slow $(PYTEST_ARGS)

# make train writes a run folder (RUN=..., default runs/train-<UTC stamp>); nothing ships
# until `make promote RUN=<that folder>`, which prints the evaluation diff first.
train: $(STAMP)
	PY=$(PY) $(if $(RUN),RUN=$(RUN)) bash scripts/train_curriculum.sh

promote: $(STAMP)
	@test -n "$(RUN)" || { echo "make promote: say which run to ship: make promote RUN=runs/train-..." >&2; exit 2; }
	$(PY) -m cadqn_sb3.export.promote $(RUN)

bench: $(STAMP)
	$(PY) benchmarks/env_step.py

clean:
	rm -rf $(VENV) out build *.egg-info
