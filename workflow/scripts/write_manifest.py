"""List the sha256 of every result; see cpd.store.provenance.write_manifest."""

from cpd.store.provenance import log_to, write_manifest

log_to(snakemake.log[0])
write_manifest(snakemake.output[0], snakemake.input, snakemake.config)
