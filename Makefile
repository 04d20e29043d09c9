# The two commands of the README: `make report` and `make test`.
VENV ?= .venv
PY := $(VENV)/bin/python
PVP := $(VENV)/bin/phongvsphys
OUT ?= reports

# BSDFs compared by the BRDF analysis of the report (phongvsphys analyze syntax).
ANALYZE_BSDFS = 'diffuse:reflectance=0.5' \
                'phong:exponent=50,lobe=phong' \
                'phong:exponent=200,lobe=blinn' \
                'roughconductor:distribution=beckmann,alpha=0.1,material=Au' \
                'roughconductor:distribution=ggx,alpha=0.1,material=Au' \
                'roughplastic:alpha=0.2,diffuse_reflectance=0.6/0.3/0.2'

.PHONY: setup report test test-fast test-readme bench clean

setup:
	@bash .ci/setup.sh

# BRDF analysis, fits and the example sweep first, so that the scene report's page includes
# them (fits and sweep points are cached: a second run recomputes neither).
report: setup
	$(PVP) analyze $(ANALYZE_BSDFS) --out $(OUT)/analyze
	$(PVP) fit --all --out $(OUT)/fit
	$(PVP) sweep sweeps/gold_plastic.toml --out $(OUT)/sweep_gold_plastic
	$(PVP) report --out $(OUT)

# Test worker processes (pytest-xdist), one per core of the project's 2-core machine; each test
# file runs in one worker, so its module fixtures are made once. A single process leaves a core
# idle in the suite's Python and NumPy phases: 617 s in one against 336 s in two (2-core AVX2 host).
TEST_WORKERS ?= 2
PYTEST := $(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadfile

test: setup
	$(PYTEST)

# The edit-and-test loop: everything but the tests marked slow (under a minute on 2 cores).
test-fast: setup
	$(PYTEST) -m "not slow"

# The README's commands that take minutes (make report, fit --all, bench, the cluster sweep...),
# run as written; CI runs it after `make test` (about 15 minutes on 2 cores).
test-readme: setup
	$(PY) -m pytest -q --readme-full -m readme_full tests/test_readme.py

bench: setup
	$(PVP) bench

clean:
	rm -rf $(OUT)/* $(VENV)
