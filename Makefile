# lmpdem: `make demo` runs the main job, `make test` the tests; both set up through `make install`.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.lmpdem-installed

.PHONY: install demo test bench validate clean

install: $(STAMP)
	$(VENV)/bin/lmpdem plugin build

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --upgrade pip "setuptools>=77"
	$(PY) -m pip install -e ".[dev]"
	touch $(STAMP)

# the main job (lmpdem/demo.py): published shape statistics -> clumps -> graded specimen ->
# uniaxial test to 80 % post-peak -> the same test at cheaper rate speed-ups (error against
# run time); prints the result. DEMO_SIZE=full: the method's AC-20 100 mm specimen (hours).
DEMO_SIZE ?= small
demo: install
	$(VENV)/bin/lmpdem demo --out runs/demo --size $(DEMO_SIZE)

# ruff and mypy first (config in pyproject.toml): any finding fails the target.
# pytest exits 5 when it collects no test: that is a failure here, like any non-zero code.
test: install
	$(VENV)/bin/ruff check lmpdem tests bench
	$(VENV)/bin/mypy lmpdem
	$(PY) -m pytest -q

# benchmarks (not tests): about an hour, plus about an hour for the 100 mm tests the first time
# (bench/speedup.py, timestep_limit.py, mpi_comm.py keep their runs in bench/out/ and reuse them);
# writes bench/results.json and prints a table
bench: install
	$(PY) bench/suite.py

# the built plugin stays in the user cache (`lmpdem plugin path`), keyed by LAMMPS version and sources
clean:
	rm -rf $(VENV) build *.egg-info
