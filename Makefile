# perilam: `make demo` and `make test` do all the set-up on a fresh machine.
PY      ?= python3
VENV    ?= .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
export NUMBA_CACHE_DIR ?= $(CURDIR)/.numba_cache
# pytest-xdist workers for `make test`: CI has 2 cores; each worker runs numba on one thread.
TEST_WORKERS ?= 2

.PHONY: venv demo test validation bench clean

venv: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/perilam cut --n 100 --steps 90000 --cut-length 1.0 --fiber-angle 45 --overwrite --out demo-out/cut
	@echo "demo pictures: demo-out/cut/*.png (damage_zoom.png, forces.png); ParaView: demo-out/cut/series.pvd"

test: $(STAMP)
	$(BIN)/python -m pytest -q -x -n $(TEST_WORKERS) --dist loadfile --no-loadscope-reorder

validation: $(STAMP)
	$(BIN)/python docs/make_validation.py

bench: $(STAMP)
	$(BIN)/python bench/tension.py
	$(BIN)/python bench/cutting.py

clean:
	rm -rf demo-out validation-out .numba_cache
