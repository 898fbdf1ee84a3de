"""Sample the demonstrations of one object's selected expert; see cpd.demos."""

import functools
import json
from pathlib import Path

from cpd.store.cache import run_cached
from cpd.store.provenance import log_to

log_to(snakemake.log[0])


def compute() -> None:
    # Imported here: a job restored from the cache never pays for torch or the simulator.
    import torch

    from cpd.config import DemosConfig, PhysicsConfig
    from cpd.demos.format import write_demos
    from cpd.demos.sample import sample_demos
    from cpd.experts.select import chosen_sha256
    from cpd.sim import EPISODE_STEPS
    from cpd.sim.evaluate import make_env
    from cpd.store.inputs import load_model
    from cpd.store.provenance import make_provenance, sha256_file

    torch.set_num_threads(1)
    object_name = snakemake.wildcards.object
    demos_config = DemosConfig.from_dict(snakemake.params.demos)
    physics = PhysicsConfig.from_dict(snakemake.params.physics)
    selection = json.loads(Path(snakemake.input.selection).read_text())
    demos = sample_demos(
        load_model(snakemake.input.model, "select_expert", chosen_sha256(selection)).policy,
        functools.partial(make_env, object_name, physics),
        demos_config.episodes,
        demos_config.seed,
        object_name=object_name,
    )
    provenance = make_provenance(
        "sample_demos",
        {
            "object": object_name,
            "demos": snakemake.params.demos,
            "physics": snakemake.params.physics,
        },
        snakemake.params.code,
        seed=demos_config.seed,
        inputs=[snakemake.input.model, snakemake.input.selection],
        at=snakemake.output[0],
    )
    write_demos(
        snakemake.output[0],
        demos,
        {
            **provenance.attributes(),
            "expert_model_sha256": sha256_file(snakemake.input.model),
            "expert_seed": int(selection["seed"]),
        },
        max_episode_steps=EPISODE_STEPS,
    )


run_cached(snakemake, compute)
