# lbganim: `make demo` runs the main job, `make test` the test suite; both set up .venv first.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: setup demo demo-deep test bench report studio clean

setup: $(STAMP)

# An editable install compiles none of the package's bytecode: where PYTHONDONTWRITEBYTECODE
# is set (as on this machine), every lbganim process compiled 17k lines again, about 0.15 s.
# numba compiles the kernels on their first call (15-27 s a kind of work): lbganim.warmup
# runs each kind once on tiny inputs, so they are compiled into the cache beside the sources.
$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	$(PY) -m compileall -q lbganim
	$(PY) -m lbganim.warmup
	touch $(STAMP)

demo: $(STAMP)
	$(PY) -m lbganim mandelbrot -o out/zoom.mp4 --points-dir out/zoom_points

# the deep zoom: to 1e-60 by perturbation (configs/deep.toml; resumable with --resume)
demo-deep: $(STAMP)
	$(PY) -m lbganim mandelbrot --config configs/deep.toml -o out/deep.mp4 --points-dir out/deep_points

test: $(STAMP)
	$(PY) -m pytest -q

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
