"""Data versioning under every stage: what made an artifact, and whether to trust it.

``provenance`` hashes configs and files and writes artifacts atomically; ``codehash``
derives what a rule executes (rule text, script, import closure) and the environment;
``cache`` is the content-addressed output cache; ``lineage`` traces and verifies a
results tree; ``inputs`` are checked reads that set a corrupt input aside; ``rows``
writes exact CSV rows.
"""
