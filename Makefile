# The two commands of the README: `make report` and `make test`.
VENV ?= .venv
PY := $(VENV)/bin/python

.PHONY: setup report test bench clean

setup:
	@bash .ci/setup.sh

report: setup
	$(VENV)/bin/phongvsphys report

test: setup
	$(PY) -m pytest -q

bench: setup
	$(VENV)/bin/phongvsphys bench

clean:
	rm -rf reports/* $(VENV)
