# lbganim: `make demo` runs the main job, `make test` the test suite; both set up .venv first.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: setup warm demo demo-deep test bench report studio clean

setup: $(STAMP) warm

# numba's on-disk cache filled with every kernel, two families at once (about 90 s of compiling
# on a fresh clone, a second or two when the cache is warm), so that the test suite's workers
# and the first render load the kernels instead of each compiling them.
warm: $(STAMP)
	$(PY) -m lbganim.warmup

# An editable install compiles none of the package's bytecode: where PYTHONDONTWRITEBYTECODE
# is set (as on this machine), every lbganim process compiled 17k lines again, about 0.15 s.
$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	$(PY) -m compileall -q lbganim
	touch $(STAMP)

demo: $(STAMP)
	$(PY) -m lbganim mandelbrot -o out/zoom.mp4 --points-dir out/zoom_points

# the deep zoom: to 1e-60 by perturbation (configs/deep.toml; resumable with --resume)
demo-deep: $(STAMP)
	$(PY) -m lbganim mandelbrot --config configs/deep.toml -o out/deep.mp4 --points-dir out/deep_points

# Two workers (pytest-xdist), a test module's tests on one worker: modules share clips, renders
# and module-level caches between their tests. pytest rewrites the asserts of the test modules and
# of its plugins' packages (hypothesis, anyio: 118 modules) in every process; with bytecode writing
# on, the controller's rewrite is cached for the workers and for later runs.
test: setup
	env -u PYTHONDONTWRITEBYTECODE $(PY) -m pytest -q -n 2 --dist loadfile

# every table, also written to docs/benchmarks.md with the date, machine and commit;
# `make bench BENCH_FLAGS=--quick` for a short check that the report is produced
BENCH_FLAGS ?=
bench: $(STAMP)
	$(PY) -m lbganim bench --report docs/benchmarks.md $(BENCH_FLAGS)

# the studio (a local web page) on the sample picture; Ctrl-C stops it
studio: $(STAMP)
	$(PY) -m lbganim studio $$($(PY) -c 'from lbganim.io.image import sample; print(sample())')

report: $(STAMP)
	$(PY) -m pip install --quiet -e '.[test,plots]'
	$(PY) -m lbganim analyze -o out/report

clean:
	rm -rf out .pytest_cache
