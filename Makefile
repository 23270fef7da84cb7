# lmpdem: `make demo` runs the main job, `make test` the tests; both set up through `make install`.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.lmpdem-installed

.PHONY: install demo test bench validate clean

install: $(STAMP)
	$(PY) -m lmpdem.plugin build

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --upgrade pip
	$(PY) -m pip install -e .
	touch $(STAMP)

# the main job: a small graded specimen (AC-16, 50 mm) built from the published shape
# statistics, then compressed to 80 % post-peak; prints the result (a few minutes)
DEMO_SPECIMEN := --set gradation=AC-16 --set specimen_diameter_m=0.05 \
                 --set specimen_height_m=0.05 --set column_height_m=0.125
demo: install
	$(VENV)/bin/lmpdem run specimen --out runs/demo/specimen --overwrite $(DEMO_SPECIMEN)
	$(VENV)/bin/lmpdem run uniaxial --out runs/demo/uniaxial --overwrite \
	    --set specimen=runs/demo/specimen

# pytest exits 5 when it collects no test: that is a failure here, like any non-zero code.
test: install
	$(PY) -m pytest -q

# benchmarks (not tests): about 20 minutes; writes bench/results.json and prints a table
bench: install
	$(PY) bench/suite.py

clean:
	rm -rf $(VENV) lmpdem/_plugins build *.egg-info
