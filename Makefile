# The two commands a new user types: `make demo` (set up, then the main demo)
# and `make test` (set up, then the whole suite, serial and 2-rank parts).
PY := .venv/bin/python
# A project-local FFCx JIT cache: no stale locks from other runs in ~/.cache.
export XDG_CACHE_HOME := $(CURDIR)/.cache
export VTK_DEFAULT_OPENGL_WINDOW := vtkEGLRenderWindow
LEVEL ?= quick
# the main demo runs on 2 ranks (mpirun refuses root unless told)
MPIRUN := mpirun $(if $(filter 0,$(shell id -u)),--allow-run-as-root) -n 2

.PHONY: setup demo test lint bench clean

setup:
	@bash scripts/setup.sh

demo: setup
	$(MPIRUN) $(PY) demos/landslide.py

# two pytest workers, one per core (a 2-rank test shares them); a file's tests stay
# on one worker, so that a module's fixture (a table of runs) is computed once; the
# long validation files first, so that the short unit files fill the end evenly
# (--no-loadscope-reorder: xdist would otherwise hand out the files with the most
# tests first, which left the one-test DFG file, a 2-rank run of minutes, to the end)
test: setup
	$(PY) -m pytest -q -n 2 --dist loadfile --no-loadscope-reorder --durations=15 \
		tests/validation tests/mpi tests/unit

lint: setup
	.venv/bin/ruff check fedem tests demos benchmarks

bench: setup
	$(PY) -m benchmarks.dfg_cylinder --level $(LEVEL)

clean:
	rm -rf .cache out .pytest_cache
	find fedem -name 'numba-*' -type d -prune -exec rm -rf {} +
