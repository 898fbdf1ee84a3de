"""Checked reads: corrupt models and demonstrations are named, set aside and rebuilt."""

from __future__ import annotations

from pathlib import Path

import pytest
from stable_baselines3 import PPO
from test_demos import PROVENANCE, TinyEnv, make_demos

from cpd.demos.format import load_checked_demos, write_demos
from cpd.store.inputs import CorruptInputError, check_readable, load_model
from cpd.store.provenance import sha256_file


@pytest.fixture
def model_path(tmp_path: Path) -> Path:
    path = tmp_path / "selected_model.zip"
    PPO("MlpPolicy", TinyEnv(), seed=0, device="cpu", n_steps=64, batch_size=32).save(path)
    return path


def test_a_good_model_with_its_recorded_sha256_loads(model_path: Path) -> None:
    model = load_model(model_path, "select_expert", sha256_file(model_path))
    assert model.observation_space.shape == TinyEnv().observation_space.shape


def test_a_corrupt_model_is_named_and_set_aside(model_path: Path) -> None:
    model_path.write_bytes(b"not a zip")
    with pytest.raises(CorruptInputError) as error:
        load_model(model_path, "train_expert")
    message = str(error.value)
    assert str(model_path) in message and "rule train_expert" in message
    assert "run the same snakemake command again" in message
    assert not model_path.exists() and model_path.with_name(model_path.name + ".corrupt").exists()


def test_a_model_that_is_not_the_recorded_one_is_refused(model_path: Path) -> None:
    with pytest.raises(CorruptInputError, match="sha256 differs from the one select_expert"):
        load_model(model_path, "select_expert", "0" * 64)
    assert not model_path.exists()


def test_truncated_demonstrations_are_set_aside_for_sample_demos(tmp_path: Path) -> None:
    path = tmp_path / "cube.h5"
    write_demos(path, make_demos(), PROVENANCE)
    assert load_checked_demos(path).n_episodes == 3
    path.write_bytes(path.read_bytes()[:500])
    with pytest.raises(CorruptInputError, match=r"cube\.h5: corrupt demonstrations.*sample_demos"):
        load_checked_demos(path)
    assert (tmp_path / "cube.h5.corrupt").exists() and not path.exists()


def test_a_missing_input_is_not_called_corrupt(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="missing"):
        load_checked_demos(tmp_path / "nothing.h5")


def test_a_file_another_job_set_aside_is_named_with_where_it_went(tmp_path: Path) -> None:
    model = tmp_path / "selected_model.zip"
    (tmp_path / "selected_model.zip.corrupt").write_bytes(b"\0" * 100)
    with pytest.raises(CorruptInputError, match="another job found it corrupt and moved it to"):
        check_readable(model)
    (tmp_path / "selected_model.zip.corrupt").unlink()
    with pytest.raises(FileNotFoundError, match="missing"):
        check_readable(model)
