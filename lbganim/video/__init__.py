"""Coherent video: the frame loop and everything a frame needs beside the LBG core.

Data flows through these modules in this order:

* :mod:`.shots` - scene cuts and shots (each shot starts from its own seed);
* :mod:`.motion` - where the frames move (the flow kept only there);
* :mod:`.active` - the active set: the cells that need iterating this frame;
* :mod:`.tone` - the regional tone rule: where a neighbourhood's mass is off its ink;
* :mod:`.animate` - the per-frame loop (:class:`~.animate.Animator`), no file formats;
* :mod:`.pipeline` - from frames to files: the animator, the sinks, resume, progress;
* :mod:`.job` - a render's arguments as one checked record, and its run (the entry point);
* :mod:`.parallel`, :mod:`.distributed`, :mod:`.cluster`, :mod:`.assemble` and
  :mod:`.forkserver` - shots rendered in parallel with Dask, the cluster, the videos joined.

This package's ``__init__`` imports nothing: :mod:`.forkserver` must stay light to import
(a parallel render starts its workers before numpy and numba are loaded).
"""
