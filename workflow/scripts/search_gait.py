"""Search the gait primitive of one expert (object, seed); see cpd.experts.gait.search_gait."""

from pathlib import Path

from cpd.store.cache import run_cached
from cpd.store.provenance import log_to

log_to(snakemake.log[0])


def compute() -> None:
    # Imported here: a job restored from the cache never pays for the simulator.
    from cpd.config import GaitConfig, PhysicsConfig
    from cpd.experts.gait import GaitFiles, search_gait
    from cpd.store.provenance import make_provenance

    object_name, seed = snakemake.wildcards.object, int(snakemake.wildcards.seed)
    params = snakemake.params
    search_gait(
        object_name,
        seed,
        GaitConfig.from_dict(params.gait),
        PhysicsConfig.from_dict(params.physics),
        GaitFiles(**{name: Path(path) for name, path in snakemake.output.items()}),
        make_provenance(
            "search_gait",
            {"object": object_name, "gait": params.gait, "physics": params.physics},
            params.code,
            seed=seed,
        ),
    )


run_cached(snakemake, compute)
