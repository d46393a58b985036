# The README's two commands: `make demo` (default vision episode) and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
LOCK := constraints.txt
UV := uv==0.13.15
# Closed-loop tests run under two OpenBLAS kernels: their figures must not depend on the
# rounding of one BLAS (docs/testing.md). Haswell needs AVX2; without it both runs use Prescott.
BLAS_A := $(shell grep -qs avx2 /proc/cpuinfo && echo Haswell || echo Prescott)
BLAS_B := Prescott
# Test files spread over one process per core (pytest-xdist); a file stays in one process, so its
# module fixtures (a set of closed-loop runs) are computed once. PYTEST_WORKERS= runs them serially.
PYTEST_WORKERS ?= -n auto --dist loadfile

.PHONY: demo test lint lock bench clean

# A plain venv (with its own pip); the packages go in through uv (pinned here), which fetches and
# unpacks them in parallel: about 25 s on the 2-core development machine, where pip took 3 min 20 s.
$(STAMP): pyproject.toml $(LOCK)
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet $(UV)
	$(BIN)/uv pip install --quiet --python $(BIN)/python -c $(LOCK) -e '.[test,ros,rerun]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/vision-hover run hover --set camera.profile=ci

test: $(STAMP)
	$(BIN)/ruff check vision_hover tests benchmarks examples
	$(BIN)/python -m mypy  # files and strictness: [tool.mypy] in pyproject.toml
	OPENBLAS_CORETYPE=$(BLAS_A) $(BIN)/python -m pytest -q $(PYTEST_WORKERS)
	OPENBLAS_CORETYPE=$(BLAS_B) $(BIN)/python -m pytest -q $(PYTEST_WORKERS) -m closed_loop

# Re-resolve the pinned versions from pyproject's ranges (all Pythons >= 3.10); then run
# `make test` on a fresh venv before committing the new constraints.txt.
lock: $(STAMP)
	$(BIN)/uv pip compile pyproject.toml --extra test --extra ros --extra rerun --universal --python-version 3.10 \
		--no-header --no-annotate -o $(LOCK)

bench: $(STAMP)
	for f in benchmarks/bench_*.py; do echo "== $$f"; $(BIN)/python $$f || exit 1; done

clean:
	rm -rf $(VENV) runs
