# Single-command entry points. Both create .venv on first use.
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
OUT     ?= out

.PHONY: demo test fuzz bench figures docs clean

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e ".[test]"
	touch $(STAMP)

demo: $(STAMP)
	mkdir -p $(OUT)
	$(BIN)/catenaria run cases/sag/default.toml -o $(OUT)/demo.nc --overwrite
	$(BIN)/catenaria compare $(OUT)/demo.nc
	$(BIN)/catenaria report $(OUT)/demo.nc -o $(OUT)/demo_report --overwrite
	@echo "demo report (figures, animation.gif, summary.md): $(OUT)/demo_report/"

test: $(STAMP)
	$(BIN)/python -m pytest -q -n 2 --dist loadfile tests

# property tests of every input path with 25x the examples of `make test` (>= 5000), wider magnitudes;
# prints the count of each outcome and every defect found
fuzz: $(STAMP)
	CATENARIA_FUZZ=1 $(BIN)/python -m pytest -q -s -p no:cacheprovider tests/test_properties.py

bench: $(STAMP)
	$(BIN)/pip install --quiet -e ".[bench]"
	$(BIN)/python bench/bench_settle.py
	$(BIN)/python bench/bench_moordyn.py
	$(BIN)/python bench/bench_seabed.py
	$(BIN)/python bench/bench_surfaces.py
	$(BIN)/python bench/bench_transient.py

figures: $(STAMP)
	$(BIN)/python postprocess/paper_figures.py -o $(OUT)/figures --overwrite

# the documentation site (Sphinx: user guide, generated case reference, executed example gallery, API)
# into docs/_build/html; any warning fails the build
DOCS_STAMP := $(VENV)/.installed-docs
$(DOCS_STAMP): $(STAMP) pyproject.toml
	$(BIN)/pip install --quiet -e ".[docs]"
	touch $(DOCS_STAMP)

docs: $(DOCS_STAMP)
	$(BIN)/sphinx-build -W --keep-going -q -b html docs docs/_build/html
	@echo "documentation: docs/_build/html/index.html"

clean:
	rm -rf $(VENV) $(OUT) docs/_build docs/_generated docs/auto_examples docs/reference/generated
