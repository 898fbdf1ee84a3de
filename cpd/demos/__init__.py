"""Stage 2, demonstrations: the selected experts' stochastic rollouts in HDF5.

Reads a selected expert; writes ``demos/{object}.h5`` (``sample``), whose layout,
provenance attributes and checked loading live in ``format``.
"""
