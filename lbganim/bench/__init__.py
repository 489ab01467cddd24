"""Benchmarks (`lbganim bench`, `make bench`): one module per part: still, video, mandelbrot,
plotter, surface, dask; `report` writes their tables to docs/benchmarks.md; and
`python -m lbganim.bench.tone` for the tone of a video against stills."""
