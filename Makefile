# Single-command entry points. Both create .venv on first use.
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
OUT     ?= out

.PHONY: demo test bench figures clean

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e ".[test]"
	touch $(STAMP)

demo: $(STAMP)
	mkdir -p $(OUT)
	$(BIN)/catenaria run cases/sag/default.toml -o $(OUT)/demo.nc --overwrite
	$(BIN)/catenaria compare $(OUT)/demo.nc

test: $(STAMP)
	$(BIN)/python -m pytest -q -n 2 --dist loadfile tests

bench: $(STAMP)
	$(BIN)/pip install --quiet -e ".[bench]"
	$(BIN)/python bench/bench_settle.py
	$(BIN)/python bench/bench_moordyn.py

figures: $(STAMP)
	$(BIN)/python postprocess/paper_figures.py -o $(OUT)/figures --overwrite

clean:
	rm -rf $(VENV) $(OUT)
