# One command sets up and runs each job from nothing: `make demo`, `make test`.
# CONSTRAINTS pins torch to the CPU wheel on this project's machines; elsewhere
# `make test CONSTRAINTS=` lets pip choose any torch the package admits.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
CONSTRAINTS ?= constraints/cpu.txt
STAMP := $(VENV)/.installed
PYTEST_ARGS ?=
# What `make lint` checks: the whole tree (pyproject.toml's extend-exclude lists what is not yet).
LINT_PATHS ?= .

.PHONY: install demo test test-slow lint train promote bench docs clean

$(STAMP): pyproject.toml $(CONSTRAINTS)
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q $(if $(CONSTRAINTS),-c $(CONSTRAINTS)) -e '.[dev]'
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	mkdir -p out/demo
	$(VENV)/bin/cadqn mission --robots 6 --targets 15 --seed 1 --png out/demo/mission.png --json out/demo/mission.json

# the fast default suite, with the reason of every skip
test: $(STAMP)
	$(PY) -m pytest -n 2 --dist loadgroup -q -rs $(PYTEST_ARGS)

# the rest: rl-zoo training, fine-tuning, Ray, wheel builds, full-size studies
test-slow: $(STAMP)
	$(PY) -m pytest -n 2 --dist loadgroup -q -rs -m slow $(PYTEST_ARGS)

lint: $(STAMP)
	$(VENV)/bin/ruff check $(LINT_PATHS)
	$(VENV)/bin/ruff format --check $(LINT_PATHS)

# make train writes a run folder (RUN=..., default runs/train-<UTC stamp>); nothing ships
# until `make promote RUN=<that folder>`, which prints the evaluation diff first.
train: $(STAMP)
	PY=$(PY) $(if $(RUN),RUN=$(RUN)) bash scripts/train_curriculum.sh

promote: $(STAMP)
	@test -n "$(RUN)" || { echo "make promote: say which run to ship: make promote RUN=runs/train-..." >&2; exit 2; }
	$(PY) -m cadqn_sb3.export.promote $(RUN)

bench: $(STAMP)
	$(PY) benchmarks/env_step.py

# The documentation site (Sphinx, furo, myst-parser): warnings are errors, and myst
# reports every Markdown link whose page or heading anchor does not exist.
DOCS_STAMP := $(VENV)/.docs-installed
$(DOCS_STAMP): $(STAMP) pyproject.toml
	$(PY) -m pip install -q $(if $(CONSTRAINTS),-c $(CONSTRAINTS)) -e '.[docs]'
	touch $(DOCS_STAMP)

docs: $(DOCS_STAMP)
	rm -rf docs/_build docs/generated
	$(PY) -m sphinx -W --keep-going -n -b html docs docs/_build/html

clean:
	rm -rf $(VENV) out build *.egg-info docs/_build docs/generated
