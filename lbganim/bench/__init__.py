"""Benchmarks (`lbganim bench`, `make bench`): one module per part: still, video, mandelbrot,
plotter, surface, dask; and `python -m lbganim.bench.tone` for the tone of a video against stills."""
