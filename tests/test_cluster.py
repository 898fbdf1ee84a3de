"""cpd.cluster and cpd.attempts: Slurm times, the MaxTime refusal, slices, the expert lock, logs."""

from __future__ import annotations

import csv
import errno
import importlib.util
import os
import subprocess
import sys
import textwrap
import time
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import pytest
import torch
from conftest import (
    REPO,
    SMOKE,
    SMOKE_RESULTS,
    SNAKEMAKE,
    copy_workflow,
    snakemake,
    tiny_config,
)

from cpd.attempts import (
    LOCK_ENV,
    SLICE_ENV,
    ExpertBusy,
    ExpertLock,
    LockUnsupported,
    SliceEnded,
    SliceTimer,
    slurm_minutes,
)
from cpd.cluster.announce import describe_run, profiles_in
from cpd.cluster.check import dry_run_verdict, partition_verdict
from cpd.cluster.limits import Partitions, UnknownPartition, parse_sinfo, parse_wall_limits
from cpd.cluster.refusal import (
    Request,
    min_slice_minutes,
    over_limit,
    refusal,
    requests_of,
    update_minutes,
)
from cpd.config import read_yaml
from cpd.experts.select import load_expert
from cpd.experts.train import ExpertFiles, train_expert
from cpd.plan import planned_jobs
from cpd.store.cache import CACHE_ENV
from cpd.store.provenance import make_provenance


@pytest.mark.parametrize(
    ("text", "minutes"),
    [
        ("30", 30),
        ("30:00", 30),
        ("2:00:00", 120),
        ("1-00:00:00", 1440),
        ("3-12", 3 * 1440 + 720),
        ("1-2:30", 1440 + 150),
        ("0:00:30", 0.5),
        ("infinite", None),
        ("UNLIMITED", None),
        ("NOT_SET", None),
    ],
)
def test_slurm_times(text: str, minutes: float | None) -> None:
    assert slurm_minutes(text) == minutes


def test_sinfo_partitions_and_default() -> None:
    partitions = parse_sinfo("short* 12:00:00\nlong 3-00:00:00\nany infinite\n")
    assert partitions.default == "short"
    assert partitions.max_minutes == {"short": 720, "long": 4320, "any": None}
    assert partitions.limit(None) == 720 and partitions.limit("any") is None
    with pytest.raises(UnknownPartition, match="'gpu' is not one of this cluster's \\(short, long"):
        partitions.limit("gpu")


def test_qos_and_association_max_wall_tighten_the_partitions() -> None:
    associations = "|2-00:00:00|normal\nlong|1-00:00:00|normal\nshort||normal,big\n"
    qos = "normal|12:00:00\nbig|\n"
    walls, several = parse_wall_limits(associations, qos)
    assert walls == {"": 720, "long": 720} and several == ["normal,big"]
    partitions = Partitions({"short": 60, "long": 4320, "any": None}, "short", walls, "note")
    assert partitions.limit("long") == 720 and partitions.limit("any") == 720
    assert partitions.limit(None) == 60


@dataclass(frozen=True)
class FakeRule:
    name: str


@dataclass(eq=False)
class FakeJob:
    rule: FakeRule
    resources: dict[str, Any]
    is_norun: bool = False
    is_local: bool = False


@dataclass(eq=False)
class FakeGroup:
    groupid: str
    jobs: list[FakeJob]
    resources: dict[str, Any] = field(default_factory=dict)


def job(rule: str, runtime: float | None, partition: str | None = None) -> FakeJob:
    resources: dict[str, Any] = {} if runtime is None else {"runtime": runtime}
    if partition:
        resources["slurm_partition"] = partition
    return FakeJob(FakeRule(rule), resources)


def test_requests_count_jobs_and_sum_groups() -> None:
    experts = [job("train_expert", 1440) for _ in range(3)]
    tables = [job("table_cpd", 5), job("manifest", 30)]
    group = FakeGroup("summary", tables, {"runtime": 35})
    requests = requests_of([*experts, *tables], lambda j: group if j in tables else None)
    assert Request("train_expert", ("train_expert",), None, 1440, 3) in requests
    assert (
        Request("group summary (manifest, table_cpd)", ("manifest", "table_cpd"), None, 35, 1)
        in requests
    )
    assert len(requests) == 2


def test_jobs_that_are_never_submitted_ask_for_nothing() -> None:
    """``all`` (nothing to run) and local rules run in the main Snakemake, not on Slurm."""
    everything = FakeJob(FakeRule("all"), {"runtime": 60}, is_norun=True)
    local = FakeJob(FakeRule("manifest"), {"runtime": 30}, is_local=True)
    assert requests_of([everything, local, job("table_cpd", 5)]) == [
        Request("table_cpd", ("table_cpd",), None, 5, 1)
    ]


PAPER = "workflow/configs/paper.yaml"
PAPER_UPDATE_MIN = 40.5  # cpd/data/job_minutes.csv: 1620 min for 40 updates


def test_an_update_is_the_measured_expert_job_over_its_updates() -> None:
    paper = {"ppo": {**read_yaml(REPO / "config.yaml")["ppo"], **read_yaml(REPO / PAPER)["ppo"]}}
    assert update_minutes(paper, "paper") == pytest.approx(PAPER_UPDATE_MIN)
    assert update_minutes(paper, "unmeasured") is None  # a scale with no expert job measured


def test_the_refusal_proposes_no_slice_shorter_than_an_update() -> None:
    """MaxTime 30 min: a paper update takes 40.5, a distillation run has no checkpoints."""
    partitions = Partitions({"short": 30, "long": None}, "short")
    requests = [
        Request("train_expert", ("train_expert",), None, 1440, 25),
        Request("distill_replay", ("distill_replay",), None, 240, 150),
    ]
    message = refusal(
        over_limit(requests, partitions), 4, "p.yaml", "short", partitions, PAPER_UPDATE_MIN
    )
    assert "Fix:" not in message and "runtime: 30" not in message and "retries:" not in message
    shortest = min_slice_minutes(PAPER_UPDATE_MIN)
    assert shortest == pytest.approx(55.625)
    assert f"it needs a partition with MaxTime >= {shortest:.4g} min" in message
    assert "it has no checkpoints, so a shorter runtime would only kill it" in message
    assert "it needs a partition with MaxTime >= 240 min" in message
    assert "(long allows all of these): --default-resources slurm_partition=long" in message


def test_a_job_in_an_unknown_partition_is_refused_naming_the_known_ones() -> None:
    partitions = Partitions({"short": 720}, "short")
    fits, message = partition_verdict(
        [Request("train_expert", ("train_expert",), "gpu", 60, 1)], partitions, 4, None
    )
    assert not fits and message.startswith("cpd: refusing to submit: partition 'gpu'")
    assert "(short; sinfo" in message
    fits, message = partition_verdict(
        [Request("train_expert", ("train_expert",), None, 60, 1)], partitions, 4, None
    )
    assert fits and "short* 720 min" in message and "MaxWall not read" in message


def test_refusal_names_the_rules_and_the_setting() -> None:
    partitions = Partitions({"short": 720, "long": None}, "short")
    requests = [
        Request("train_expert", ("train_expert",), None, 1440, 100),
        Request("distill_replay", ("distill_replay",), None, 240, 150),
        Request("sample_demos", ("sample_demos",), "long", 2000, 5),
    ]
    over = over_limit(requests, partitions)
    assert [request.name for request, _ in over] == ["train_expert"]
    message = refusal(over, retries=4, default_partition="short", update_min=PAPER_UPDATE_MIN)
    assert (
        "train_expert: 100 job(s) of 1440 min (24 h); partition short (the default) allows 720 min"
        in message
    )
    assert "    train_expert:\n      runtime: 720" in message
    # 5 attempts of 24 h are kept as 10 slices of 12 h.
    assert "retries: 10 (now 4)" in message
    assert "workflow/profiles/slurm/config.yaml" in message
    assert 'Or choose a partition with a longer MaxTime (sinfo -o "%P %l")' in message


def test_refusal_of_a_group_names_no_member_runtime_and_a_partition_that_fits() -> None:
    partitions = Partitions({"short": 60, "long": None}, "short")
    group = Request("group summary (manifest, table_cpd)", ("manifest", "table_cpd"), None, 165, 1)
    message = refusal(over_limit([group], partitions), 4, "p.yaml", "short", partitions)
    assert "Fix:" not in message and "runtime: 60" not in message
    assert "lower its group-components in p.yaml" in message
    assert "(long allows all of these): --default-resources slurm_partition=long" in message


def test_the_run_says_which_config_it_merged() -> None:
    config = {
        "objects": ["cube"],
        "expert_seeds": [0, 1],
        "ppo": {"total_timesteps": 100},
        "physics": {"bullet_time_step": 0.0002},
        "runs": 1,
        "results_dir": "results-site",
    }
    profile = ("workflow/profiles/slurm/config.yaml", ["workflow/configs/paper.yaml"])
    same = describe_run(
        ["config.yaml", "workflow/configs/paper.yaml", "site.yaml"], config, profile
    )
    assert len(same) == 1 and "scale: paper" in same[0] and "results_dir: results-site" in same[0]
    swapped = describe_run(["config.yaml", "site.yaml"], config, profile)
    assert "scale: default" in swapped[0]
    assert "replaces the profile's configfile" in swapped[1]
    assert swapped[1].endswith("--configfile workflow/configs/paper.yaml site.yaml")
    # The smoke config is a scale of its own: merging paper.yaml under it would make
    # its experts the paper's PPO in results-smoke/, so that is not suggested.
    smoke = describe_run(["config.yaml", SMOKE], config, profile, own_scales=[SMOKE])
    assert "scale: smoke" in smoke[0] and "--configfile workflow/configs/paper.yaml" not in smoke[1]
    assert f"This run is the smoke scale on its own ({SMOKE} sets results_dir)" in smoke[1]


def test_profiles_from_the_command_line(tmp_path: Path) -> None:
    (tmp_path / "p").mkdir()
    (tmp_path / "p" / "config.yaml").write_text("configfile: a.yaml\n")
    argv = ["snakemake", "--profile", str(tmp_path / "p"), f"--profile={tmp_path / 'missing'}"]
    assert profiles_in(argv, environ={}) == [tmp_path / "p" / "config.yaml"]
    assert profiles_in(["snakemake"], environ={"SNAKEMAKE_PROFILE": str(tmp_path / "p")}) == [
        tmp_path / "p" / "config.yaml"
    ]


def test_a_profile_named_not_given_by_path_is_found(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """As Snakemake looks a name up: in the working directory (and the user's config dirs)."""
    (tmp_path / "site").mkdir()
    (tmp_path / "site" / "config.yaml").write_text("configfile: a.yaml\n")
    monkeypatch.chdir(tmp_path)
    assert profiles_in(["snakemake", "--profile", "site"], environ={}) == [
        Path("site", "config.yaml")
    ]


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def test_slice_stops_when_the_next_update_would_not_fit() -> None:
    clock = Clock()
    timer = SliceTimer(3600, clock)  # reserve: 300 s
    assert not timer.should_stop()  # the first rollout always starts
    for _ in range(5):  # updates of 10 min: stop once less than 12.5 + 5 min are left
        clock.now += 600
        stop = timer.should_stop()
        if stop:
            break
    assert stop and clock.now == 3000 and timer.longest_update_s == 600  # 20 min left at 2400


LOCK_HOLDER = textwrap.dedent(
    """
    import logging, sys, time
    from pathlib import Path
    from cpd.attempts import ExpertLock
    logging.basicConfig(level=logging.INFO)
    lock = ExpertLock(Path(sys.argv[1]), poll_s=0.1)
    print("locked", flush=True)
    time.sleep(float(sys.argv[2]))
    """
)


def test_a_second_job_for_the_same_expert_waits_naming_the_first(tmp_path: Path) -> None:
    checkpoint = tmp_path / "seed0.ckpt"
    env = {**os.environ, "SLURM_JOB_ID": "4242"}
    holder = subprocess.Popen(
        [sys.executable, "-c", LOCK_HOLDER, str(checkpoint), "120"],
        stdout=subprocess.PIPE,
        text=True,
        env=env,
    )
    second = None
    try:
        assert holder.stdout is not None and holder.stdout.readline() == "locked\n"
        second = subprocess.Popen(
            [sys.executable, "-c", LOCK_HOLDER, str(checkpoint), "0"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        with pytest.raises(subprocess.TimeoutExpired):  # waiting, not exiting
            second.wait(timeout=3)
        with pytest.raises(ExpertBusy):
            ExpertLock(checkpoint, wait=False)
    finally:
        holder.kill()
        holder.wait()
    # The kernel drops the lock of a dead job: the waiting one takes over and succeeds.
    assert second is not None
    out, err = second.communicate(timeout=60)
    assert second.returncode == 0 and out == "locked\n"
    assert f"pid {holder.pid} on " in err and "Slurm job 4242" in err and "waiting for it" in err
    assert not checkpoint.exists()  # the lock file is beside the directory, not in it
    assert (tmp_path / "seed0.ckpt.lock").read_text().startswith(f"pid {second.pid} on ")


@pytest.mark.slow
def test_a_rerun_beside_a_leftover_expert_job_waits_and_spends_no_retry(tmp_path: Path) -> None:
    """The drill of docs/cluster.md without Slurm: the main Snakemake killed (its expert
    job lives on), --unlock, the rerun; its job waits for the leftover's lock, resumes at
    its end and succeeds at the first attempt."""
    workflow = copy_workflow(tmp_path)
    (workflow / "longer.yaml").write_text("ppo: {total_timesteps: 18000, eval_every: 3000}\n")
    args = [f"{SMOKE_RESULTS}/experts/cube/seed0/best_model.zip", "--configfile", SMOKE]
    args.append("longer.yaml")
    log = workflow / "logs" / "smoke" / "train_expert" / "cube" / "seed0.log"
    history = log.with_name(log.name + ".history")
    first = subprocess.Popen(
        [*SNAKEMAKE, "-j1", *args],
        cwd=workflow,
        env={**os.environ, CACHE_ENV: "off"},
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and not (
        history.is_file() and "training cube seed 0 from step 0" in history.read_text()
    ):
        time.sleep(0.5)
    first.kill()  # the main Snakemake only: its job goes on, as a Slurm job would
    first.wait()
    assert snakemake(workflow, "--unlock", *args).returncode == 0
    rerun = snakemake(workflow, "-j1", "--rerun-incomplete", *args, timeout=600)
    assert rerun.returncode == 0, rerun.stdout[-3000:]
    assert "Trying to restart" not in rerun.stdout
    text = history.read_text()
    assert "is being trained by another job" in text and "waiting for it" in text
    assert "training cube seed 0 from step 18000 to 18000" in text


@pytest.mark.parametrize("code", [errno.ENOSYS, errno.EOPNOTSUPP, errno.ENOLCK])
def test_a_file_system_without_flock_gets_a_clear_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, code: int
) -> None:
    """As Lustre mounted noflock answers: the error says what to mount or set."""

    def refuse(*_: object) -> None:
        raise OSError(code, os.strerror(code))

    monkeypatch.setattr("cpd.attempts.fcntl.flock", refuse)
    with pytest.raises(LockUnsupported, match="does not support flock") as refused:
        ExpertLock(tmp_path / "seed0.ckpt")
    assert f"{LOCK_ENV}=off" in str(refused.value)
    ExpertLock(tmp_path / "seed0.ckpt", environ={LOCK_ENV: "off"}).release()


# One rollout = one 100-step episode, so resuming after a rollout is exact.
TINY_PPO = {
    "total_timesteps": 300,
    "n_steps": 100,
    "batch_size": 100,
    "n_epochs": 2,
    "eval_every": 100,
}


def train(directory: Path) -> Any:
    config = tiny_config(ppo=TINY_PPO)
    return train_expert(
        "cube",
        0,
        config.ppo,
        config.physics,
        ExpertFiles(
            *(
                directory / name
                for name in (
                    "best.zip",
                    "final.zip",
                    "evaluations.csv",
                    "meta.json",
                    "timing.json",
                    "top.zip",
                )
            )
        ),
        directory / "seed0.ckpt",
        make_provenance("train_expert", {"ppo": TINY_PPO}, "test-code", seed=0),
    )


@pytest.mark.slow
def test_an_expert_in_slices_ends_as_one_uninterrupted_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(SLICE_ENV, "0.001")  # every slice stops after its first update
    steps = []
    for _ in range(5):
        try:
            result = train(tmp_path / "sliced")
            break
        except SliceEnded as ended:
            steps.append(int(str(ended).split()[4]))
    assert steps == [100, 200] and result.resumed_from_step == 200
    monkeypatch.delenv(SLICE_ENV)
    train(tmp_path / "straight")
    for a, b in zip(
        load_expert(tmp_path / "sliced" / "final.zip").policy.parameters(),
        load_expert(tmp_path / "straight" / "final.zip").policy.parameters(),
        strict=True,
    ):
        assert torch.equal(a, b)


def fake_slurm(directory: Path, max_time: str, max_wall: str = "") -> dict[str, str]:
    """sinfo with one partition of ``max_time``, sacctmgr with one association of
    ``max_wall``; squeue answers nothing; sbatch must not run."""
    directory.mkdir()
    scripts = {
        "sinfo": f'echo "short* {max_time}"',
        "sacctmgr": f'case "$*" in *assoc*) echo "|{max_wall}|normal";; *) echo "normal|";; esac',
        "squeue": "exit 0",
        "sbatch": 'echo "sbatch must not run: $*" >&2; exit 1',
    }
    for name, body in scripts.items():
        (directory / name).write_text(f"#!/bin/sh\n{body}\n")
        (directory / name).chmod(0o755)
    return {"PATH": f"{directory}{os.pathsep}{os.environ['PATH']}"}


CPD = str(Path(sys.executable).with_name("cpd"))  # the console script beside python
PROFILE_DIR = "workflow/profiles/slurm"
DRY_RUN = """
rule train_expert:
    output: results-paper/experts/cube/seed0/best_model.zip
    jobid: 4
    benchmark: logs/paper/benchmarks/train_expert/cube/seed0.tsv
    resources: tmpdir=/tmp, mem_mb=3000, mem=3 GB, runtime=1440, cpus_per_task=1
rule train_expert:
    output: results-paper/experts/cube/seed1/best_model.zip
    resources: tmpdir=/tmp, mem_mb=3000, mem=3 GB, runtime=1440, cpus_per_task=1
rule table_cpd:
    resources: tmpdir=/tmp, runtime=30, slurm_partition=short
localrule all:
    resources: tmpdir=/tmp, runtime=60
"""


def test_a_dry_run_gets_the_same_verdict(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """cpd plan's verdict from the jobs a dry run prints; local rules do not count."""
    jobs = planned_jobs(DRY_RUN)
    assert [(j.rule, j.local, j.resource("runtime")) for j in jobs] == [
        ("train_expert", False, "1440"),
        ("train_expert", False, "1440"),
        ("table_cpd", False, "30"),
        ("all", True, "60"),
    ]
    paper = {"ppo": {**read_yaml(REPO / "config.yaml")["ppo"], **read_yaml(REPO / PAPER)["ppo"]}}
    monkeypatch.setenv("PATH", fake_slurm(tmp_path / "bin", "12:00:00")["PATH"])
    verdict = dry_run_verdict(jobs, paper, "paper", retries=4)
    assert verdict is not None and verdict.startswith("cpd: refusing to submit: 1 rule(s)")
    assert "train_expert: 2 job(s) of 1440 min (24 h)" in verdict and "all:" not in verdict
    assert "retries: 10 (now 4)" in verdict
    assert (
        dry_run_verdict(planned_jobs("rule a:\n    resources: tmpdir=/tmp\n"), paper, "paper", 4)
        is None
    )


@pytest.mark.slow
def test_cpd_plan_names_the_cluster_verdict(tmp_path: Path) -> None:
    """A dry run with the Slurm profile through cpd plan, against a fake sinfo."""
    workflow = copy_workflow(tmp_path)
    target = f"{SMOKE_RESULTS}/tables/cpd_M100.csv"
    plan = subprocess.run(
        [CPD, "plan", target, "--profile", PROFILE_DIR, "--configfile", SMOKE],
        cwd=workflow,
        env={**os.environ, **fake_slurm(tmp_path / "fakebin", "12:00:00")},
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert plan.returncode == 0, plan.stdout + plan.stderr
    assert "cpd: refusing to submit" in plan.stdout
    assert "train_expert: 4 job(s) of 1440 min (24 h); partition short (the default)" in plan.stdout


@pytest.mark.slow
def test_the_profile_refuses_before_submitting_jobs_over_max_time(tmp_path: Path) -> None:
    """The onstart check with the slurm executor: the partition allows 24 h, the
    association 12 h (a fake sinfo and sacctmgr); the tighter refuses, no sbatch."""
    workflow = copy_workflow(tmp_path)
    result = snakemake(
        workflow,
        *("--profile", "workflow/profiles/slurm", f"{SMOKE_RESULTS}/tables/cpd_M100.csv"),
        *("--configfile", "workflow/configs/paper.yaml", SMOKE),
        env=fake_slurm(tmp_path / "fakebin", "1-00:00:00", max_wall="12:00:00"),
        timeout=300,
    )
    output = result.stdout
    assert result.returncode != 0, output
    assert "sbatch must not run" not in output and "submitted with SLURM jobid" not in output
    assert "cpd: refusing to submit" in output
    assert "partition short (the default) allows 720 min (12 h)" in output
    assert "    train_expert:\n      runtime: 720" in output
    first = next(line for line in output.splitlines() if line.startswith("cpd: "))
    assert first.startswith(f"cpd: config config.yaml + workflow/configs/paper.yaml + {SMOKE};")


@pytest.mark.slow
def test_a_dry_run_prints_the_same_verdict(tmp_path: Path) -> None:
    """-n never calls onstart: the verdict comes after the plan, and the dry run exits 0."""
    workflow = copy_workflow(tmp_path)
    result = snakemake(
        workflow,
        *("-n", "--profile", PROFILE_DIR, f"{SMOKE_RESULTS}/tables/cpd_M100.csv"),
        *("--configfile", SMOKE),
        env=fake_slurm(tmp_path / "fakebin", "30"),
        timeout=300,
    )
    output = result.stdout
    assert result.returncode == 0, output
    plan_end = output.index("This was a dry-run")
    verdict = output.index("cpd: refusing to submit: 5 rule(s)")
    assert verdict > plan_end and "sbatch must not run" not in output
    assert "distill_replay: 4 job(s) of 240 min (4 h); partition short (the default)" in output
    assert "all:" not in output[verdict:]


ATTEMPT = textwrap.dedent(
    """
    import logging, os, signal, sys, time
    from cpd.store.provenance import log_to
    log_to(sys.argv[1])
    logging.getLogger("cpd").info("attempt %s", sys.argv[2])
    if sys.argv[2] == "term":
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(30)
    """
)


def load_job_times() -> Any:
    spec = importlib.util.spec_from_file_location("job_times", REPO / "benchmarks" / "job_times.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["job_times"] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def test_logs_and_times_keep_every_attempt(tmp_path: Path) -> None:
    logs = tmp_path / "logs"
    log = logs / "train_expert" / "cube" / "seed0.log"
    codes = []
    for attempt, job in (("one", "11"), ("term", "12"), ("three", None)):
        log.unlink(missing_ok=True)  # as Snakemake does before each attempt
        env = {k: v for k, v in os.environ.items() if k != "SLURM_JOB_ID"}
        run = subprocess.run(
            [sys.executable, "-c", ATTEMPT, str(log), attempt],
            env=env if job is None else {**env, "SLURM_JOB_ID": job},
            timeout=60,
            check=False,
        )
        codes.append(run.returncode)
    assert codes == [0, 128 + 15, 0]  # SIGTERM unwinds and exits, recording its attempt
    assert log.read_text().count("==== attempt started") == 1 and "attempt three" in log.read_text()
    history = Path(f"{log}.history").read_text()
    assert history.count("==== attempt started") == 3
    assert ", Slurm job 11 ====" in history and ", Slurm job 12 ====" in history
    assert "terminated (signal 15)" in history and "attempt one" in history
    with open(f"{log}.attempts.tsv", newline="") as handle:
        rows = list(csv.DictReader(handle, delimiter="\t"))
    assert [row["slurm_job_id"] for row in rows] == ["11", "12", ""]

    # The benchmark (last attempt only) is replaced by the sum of the attempts;
    # an attempt killed before it could write its row is counted apart.
    benchmark = logs / "benchmarks" / "train_expert" / "cube" / "seed0.tsv"
    benchmark.parent.mkdir(parents=True)
    benchmark.write_text("s\tcpu_time\n1.0\t1.0\n")
    other = logs / "benchmarks" / "sample_demos" / "cube.tsv"
    other.parent.mkdir(parents=True)
    other.write_text("s\tcpu_time\n5.0\t5.0\n")
    with open(f"{log}.history", "a") as handle:
        handle.write("==== attempt started 2026-01-01T00:00:00Z on node, pid 1 ====\n")
    times = load_job_times().job_times(logs / "benchmarks")
    expert = times["train_expert"]["cube/seed0"]
    assert expert.attempts == 3 and expert.unrecorded == 1
    assert expert.seconds == pytest.approx(sum(float(row["s"]) for row in rows))
    assert times["sample_demos"]["cube"].seconds == 5.0


def test_times_since_a_run_started_leave_earlier_runs_out(tmp_path: Path) -> None:
    """A logs directory reused by a later run: ``since`` counts that run's attempts only."""
    module = load_job_times()
    logs = tmp_path / "logs"
    demos = logs / "sample_demos" / "cube.log.attempts.tsv"
    demos.parent.mkdir(parents=True)
    demos.write_text(
        "start\tend\ts\tslurm_job_id\thost\tpid\n"
        "2026-12-23T22:49:06Z\t2026-12-23T22:56:14Z\t428.5\t\tvm\t1\n"
        "2026-12-24T00:55:22Z\t2026-12-24T01:02:36Z\t434.5\t\tvm\t2\n"
    )
    gait = logs / "search_gait" / "cube" / "seed0.log.attempts.tsv"
    gait.parent.mkdir(parents=True)
    gait.write_text(
        "start\tend\ts\tslurm_job_id\thost\tpid\n2026-12-23T20:00:00Z\t2026-12-23T20:06:00Z\t360\t\tvm\t3\n"
    )
    (logs / "benchmarks").mkdir()
    since = datetime(2026, 12, 24, 0, 53, tzinfo=UTC)
    times = module.job_times(logs / "benchmarks", since=since)
    assert times["sample_demos"]["cube"] == module.Job(434.5, 1)
    assert "cube/seed0" not in times.get("search_gait", {})
    everything = module.job_times(logs / "benchmarks")
    assert everything["sample_demos"]["cube"].attempts == 2
    assert everything["search_gait"]["cube/seed0"].seconds == 360
