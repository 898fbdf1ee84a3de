"""Stage 5, recordings: a policy's rollout on an object as a rerun ``.rrd`` file.

Reads a model; writes ``recordings/{policy}_{object}.rrd`` (``record``), opened with
``rerun FILE.rrd``.
"""
