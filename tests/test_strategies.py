"""Memory strategies on small synthetic demonstrations."""

from functools import cache

import numpy as np
import pytest

from cpd.demos.format import Demonstrations
from cpd.distill.herding import episode_features, herding_order
from cpd.distill.settings import (
    BASELINE_STRATEGIES,
    MEMORYLESS_STRATEGIES,
    PRIORITISED_STRATEGIES,
    REPLAY_STRATEGIES,
    STREAM_WITHOUT_M,
)
from cpd.distill.strategies import (
    RESERVOIR_WEIGHT_FLOOR,
    STRATEGIES,
    Cumulative,
    Joint,
    Naive,
    ReplayBR,
    ReplayEX,
    ReplayHerding,
    ReplayRP,
    ReplayRPR,
    Strategy,
    concatenate_experiences,
    episodes_kept,
    make_strategy,
)

T = 4  # transitions per episode
REPLAY = ["ReplayBR", "ReplayEX", "ReplayRP", "ReplayRPR", "ReplayHerding"]


def make_experience(
    name: str, n_episodes: int, seed: int, returns: list[float] | None = None
) -> Demonstrations:
    """Episodes of T transitions; distinct returns (some negative) unless given, and task
    scores ranked in the opposite order to returns."""
    rng = np.random.default_rng(seed)
    n = n_episodes * T
    if returns is None:
        returns = rng.permutation(n_episodes) * 10.0 - 25.0
    episode_return = np.asarray(returns, dtype=np.float64)
    actions = rng.uniform(-1, 1, (n, 2)).astype(np.float32)
    return Demonstrations(
        object_name=name,
        obs=rng.standard_normal((n, 3)).astype(np.float32),
        actions=actions,
        action_mean=actions.copy(),
        action_log_std=np.full_like(actions, -1.0),
        rewards=np.zeros(n, np.float32),
        episode=np.repeat(np.arange(n_episodes), T),
        episode_return=episode_return,
        episode_score=-episode_return,
    )


def run_stream(strategy: Strategy, stream: list[Demonstrations]) -> list:
    """Feed the stream; return (training data, memory after update) per experience."""
    history = []
    for experience in stream:
        data = strategy.training_data(experience)
        strategy.update(experience)
        history.append((data, strategy.memory))
    return history


STREAM = [make_experience(f"object{i}", n, seed=i) for i, n in enumerate([5, 1, 5, 5])]


@pytest.mark.parametrize("name", REPLAY)
def test_replay_groups_hold_exact_balanced_quotas(name):
    memory_size = 3  # episodes: 12 transitions
    strategy = make_strategy(name, memory_size, episode_length=T, seed=0)
    for k, (_, memory) in enumerate(run_stream(strategy, STREAM), start=1):
        quota = memory_size * T // k
        assert [g.object_name for g in memory] == [e.object_name for e in STREAM[:k]]
        sizes = [g.transitions.n_transitions for g in memory]
        assert sizes == [min(e.n_transitions, quota) for e in STREAM[:k]]
        assert sum(sizes) <= memory_size * T
    # object1 has 4 transitions: below its quota of 6 after 2 experiences it is kept whole.
    assert sizes == [3, 3, 3, 3]


@pytest.mark.parametrize("name", REPLAY)
def test_groups_are_rows_of_their_experience_and_shrink_to_subsets(name):
    strategy = make_strategy(name, 3, episode_length=T, seed=1)
    previous: dict[str, set[int]] = {}
    for _, memory in run_stream(strategy, STREAM):
        for group, experience in zip(memory, STREAM, strict=False):
            assert len(set(group.rows.tolist())) == group.rows.shape[0]
            np.testing.assert_array_equal(group.transitions.obs, experience.obs[group.rows])
            np.testing.assert_array_equal(group.transitions.actions, experience.actions[group.rows])
            rows = set(group.rows.tolist())
            assert rows <= previous.get(group.object_name, rows)
            previous[group.object_name] = rows


def test_replay_br_keeps_a_uniform_subset():
    """Over seeds, every transition is kept with probability quota / n, before and after
    the group shrinks."""
    experience, other = make_experience("a", 5, seed=0), make_experience("b", 5, seed=1)
    n_draws, n = 2000, experience.n_transitions
    kept_first, kept_shrunk = np.zeros(n), np.zeros(n)
    for seed in range(n_draws):
        strategy = ReplayBR(memory_episodes=2, episode_length=T, seed=seed)
        (_, first), (_, shrunk) = run_stream(strategy, [experience, other])
        kept_first[first[0].rows] += 1
        kept_shrunk[shrunk[0].rows] += 1
    np.testing.assert_allclose(kept_first / n_draws, 8 / n, atol=0.045)
    np.testing.assert_allclose(kept_shrunk / n_draws, 4 / n, atol=0.045)


def test_replay_rp_keeps_the_highest_return_episodes():
    experience = make_experience("a", 5, seed=0, returns=[3.0, -7.0, 12.0, 0.5, 9.0])
    strategy = ReplayRP(memory_episodes=2, episode_length=T)
    history = run_stream(
        strategy, [experience, make_experience("b", 5, 1), make_experience("c", 5, 2)]
    )
    kept_episodes = [experience.episode[memory[0].rows].tolist() for _, memory in history]
    assert sorted(kept_episodes[0]) == [2] * T + [4] * T  # the two best, whole
    assert kept_episodes[1] == [2] * T  # quota 4: the best episode
    assert kept_episodes[2] == [2, 2]  # quota floor(8 / 3) = 2
    np.testing.assert_array_equal(history[2][1][0].rows, [8, 9])  # first rows of episode 2


def test_replay_rp_breaks_ties_by_episode_index_and_can_rank_by_score():
    tied = make_experience("a", 4, seed=0, returns=[1.0, 5.0, 5.0, 0.0])
    ((_, memory),) = run_stream(ReplayRP(1, episode_length=T), [tied])
    assert experience_episodes(tied, memory[0].rows) == {1}
    by_score = ReplayRP(1, episode_length=T, priority="score")  # score = -return here
    ((_, memory),) = run_stream(by_score, [tied])
    assert experience_episodes(tied, memory[0].rows) == {3}


def experience_episodes(experience: Demonstrations, rows: np.ndarray) -> set[int]:
    return set(experience.episode[rows].tolist())


def successive_sampling_inclusion(weights: tuple[float, ...], n_draws: int) -> np.ndarray:
    """Exact probability that each item is in a weighted sample without replacement of
    ``n_draws`` items (draw one with probability proportional to weight, remove, repeat)."""

    @cache
    def inclusion(remaining: frozenset[int], draws_left: int) -> np.ndarray:
        probability = np.zeros(len(weights))
        if draws_left == 0:
            return probability
        total = sum(weights[i] for i in remaining)
        for i in remaining:
            p = weights[i] / total
            probability[i] += p
            probability += p * inclusion(remaining - {i}, draws_left - 1)
        return probability

    return inclusion(frozenset(range(len(weights))), n_draws)


def test_replay_rpr_is_a_weighted_sample_without_replacement():
    returns = [10.0, 0.0, 3.0, 1.0]
    experience = make_experience("a", 4, seed=0, returns=returns)
    shifted = np.array(returns) - min(returns)
    episode_weight = shifted / shifted.max() + RESERVOIR_WEIGHT_FLOOR
    weights = tuple(episode_weight[experience.episode].tolist())
    expected = successive_sampling_inclusion(weights, n_draws=2 * T)  # M = 2 episodes

    n_draws = 3000
    kept = np.zeros(experience.n_transitions)
    for seed in range(n_draws):
        ((_, memory),) = run_stream(ReplayRPR(2, episode_length=T, seed=seed), [experience])
        kept[memory[0].rows] += 1
    frequency = kept / n_draws
    np.testing.assert_allclose(frequency, expected, atol=0.035)
    per_episode = frequency.reshape(4, T).mean(axis=1)
    assert list(np.argsort(per_episode)) == list(np.argsort(returns))
    # The test can tell a weighted sample from uniform (0.5) and from top-return (0 or 1).
    assert np.abs(expected - 0.5).max() > 0.2
    assert np.abs(expected - np.round(expected)).max() > 0.2


def test_replay_strategies_train_on_the_full_current_experience_plus_memory():
    for name in ["ReplayBR", "ReplayRP", "ReplayRPR"]:
        strategy = make_strategy(name, 3, episode_length=T, seed=0)
        memory_before = ()
        for experience, (data, memory) in zip(STREAM, run_stream(strategy, STREAM), strict=True):
            np.testing.assert_array_equal(data.current.obs, experience.obs)
            if not memory_before:
                assert data.memory is None
            else:
                stored = np.concatenate([g.transitions.obs for g in memory_before])
                np.testing.assert_array_equal(data.memory.obs, stored)
            memory_before = memory


def test_replay_ex_trains_on_its_subsampled_buffer_only():
    strategy = ReplayEX(memory_episodes=3, episode_length=T, seed=0)
    for k, (data, memory) in enumerate(run_stream(strategy, STREAM), start=1):
        assert data.memory is None
        np.testing.assert_array_equal(
            data.current.obs, np.concatenate([g.transitions.obs for g in memory])
        )
        assert data.current.n_transitions <= 3 * T
        assert len(memory) == k
    # After the first experience (20 transitions) it trained on 12, not on all of it.
    first_data = run_stream(ReplayEX(3, episode_length=T), STREAM[:1])[0][0]
    assert first_data.current.n_transitions == 12


def test_naive_sees_only_the_current_experience():
    for experience, (data, memory) in zip(STREAM, run_stream(Naive(), STREAM), strict=True):
        assert data.memory is None and memory == ()
        np.testing.assert_array_equal(data.current.obs, experience.obs)
        np.testing.assert_array_equal(data.current.actions, experience.actions)


def test_cumulative_sees_every_experience_so_far():
    for k, (data, _) in enumerate(run_stream(Cumulative(), STREAM), start=1):
        assert data.memory is None
        seen = STREAM[:k]
        np.testing.assert_array_equal(data.current.obs, np.concatenate([e.obs for e in seen]))
        np.testing.assert_array_equal(
            data.current.action_log_std, np.concatenate([e.action_log_std for e in seen])
        )


def test_joint_trains_once_on_the_concatenated_stream():
    joint = concatenate_experiences(STREAM)
    assert joint.n_transitions == sum(e.n_transitions for e in STREAM)
    assert joint.n_episodes == sum(e.n_episodes for e in STREAM)
    np.testing.assert_array_equal(np.unique(joint.episode), np.arange(joint.n_episodes))
    np.testing.assert_array_equal(
        joint.episode_return[joint.episode][-1], STREAM[-1].episode_return[-1]
    )
    strategy = Joint()
    ((data, _),) = run_stream(strategy, [joint])
    np.testing.assert_array_equal(data.current.obs, joint.obs)
    with pytest.raises(RuntimeError, match="Joint trains once"):
        strategy.training_data(joint)


def test_same_seed_same_memory_other_seed_other_memory():
    def rows(seed: int) -> list[list[int]]:
        memory = run_stream(make_strategy("ReplayRPR", 3, episode_length=T, seed=seed), STREAM)[-1][
            1
        ]
        return [g.rows.tolist() for g in memory]

    assert rows(7) == rows(7)
    assert rows(7) != rows(8)


def test_protocol_misuse_raises():
    strategy = ReplayBR(3, episode_length=T)
    with pytest.raises(RuntimeError, match="must follow training_data"):
        strategy.update(STREAM[0])
    strategy.training_data(STREAM[0])
    with pytest.raises(RuntimeError, match="before update"):
        strategy.training_data(STREAM[1])
    with pytest.raises(RuntimeError, match="same experience"):
        strategy.update(STREAM[1])


def test_factory_names_and_errors():
    # The paper's section IV names these; strategies of our own may join the registry.
    paper = {"Naive", "Cumulative", "Joint", "ReplayBR", "ReplayEX", "ReplayRP", "ReplayRPR"}
    assert {name for name, cls in STRATEGIES.items() if cls.in_paper} == paper
    assert isinstance(make_strategy("Naive"), Naive)
    assert make_strategy("ReplayRPR", 10, priority="score").priority == "score"
    assert make_strategy("ReplayBR", 10).capacity == 1000
    with pytest.raises(ValueError, match="valid strategies: Naive, Cumulative"):
        make_strategy("GEM", 10)
    with pytest.raises(ValueError, match="memory_episodes"):
        make_strategy("ReplayBR")
    with pytest.raises(ValueError, match="valid priorities"):
        make_strategy("ReplayRP", 10, priority="reward")


@pytest.mark.parametrize(
    ("memory_size", "demo_episodes", "kept"),
    [
        (10, 1000, 10),
        (100, 1000, 100),
        (1000, 1000, 1000),
        (10, 500, 5),
        (100, 500, 50),
        (1000, 500, 500),
        (100, 2, 1),
        (10, 20, 1),
    ],
)
def test_memory_keeps_the_papers_share_of_a_demonstration(
    memory_size: int, demo_episodes: int, kept: int
) -> None:
    """M counts episodes of the paper's 1000-episode demonstration: 10 / 100 / 1000 keep
    1% / 10% / 100% of any demonstration, and never nothing."""
    assert episodes_kept(memory_size, demo_episodes) == kept


def test_the_workflows_strategy_lists_derive_from_the_traits():
    assert REPLAY_STRATEGIES == ("ReplayBR", "ReplayEX", "ReplayRP", "ReplayRPR", "ReplayHerding")
    assert BASELINE_STRATEGIES == ("Naive", "Cumulative")
    assert MEMORYLESS_STRATEGIES == ("Naive", "Cumulative", "Joint", "LwF", "OnlineEWC")
    assert STREAM_WITHOUT_M == ("Naive", "Cumulative", "LwF", "OnlineEWC")
    assert PRIORITISED_STRATEGIES == ("ReplayRP", "ReplayRPR")
    # The package's own (a test may have loaded a strategy file of its own: test_config).
    stores = {n: c.stores for n, c in STRATEGIES.items() if c.__module__.startswith("cpd.")}
    assert stores == {
        **dict.fromkeys(("Cumulative", *REPLAY_STRATEGIES), "episodes"),
        **dict.fromkeys(("Naive", "Joint"), "nothing"),
        **dict.fromkeys(("LwF", "OnlineEWC"), "parameters"),
    }
    ours = [n for n, c in STRATEGIES.items() if not c.in_paper and n in stores]
    assert ours == ["ReplayHerding", "LwF", "OnlineEWC"]
    for name, cls in STRATEGIES.items():
        if cls.keeps_memory:  # a replay strategy needs M; the others ignore it
            with pytest.raises(ValueError, match="memory_episodes"):
                make_strategy(name)
        else:
            assert make_strategy(name, 10).memory == ()


def test_herding_keeps_the_clusters_in_proportion() -> None:
    """18 episodes near A and 2 near B: herding's first 10 are 9 A and 1 B, whose mean is
    the whole set's; a uniform draw of 10 gets 0 or 2 B in about half of the draws."""
    rng = np.random.default_rng(0)
    features = np.array([[1.0, 0.0]] * 18 + [[0.0, 1.0]] * 2) + rng.normal(0, 1e-3, (20, 2))
    order = herding_order(features)
    assert sorted(order.tolist()) == list(range(20))
    first = order[:10]
    assert (first >= 18).sum() == 1
    np.testing.assert_allclose(features[first].mean(0), features.mean(0), atol=1e-3)
    draws = [(rng.permutation(20)[:10] >= 18).sum() for _ in range(1000)]
    assert 0.4 < np.mean([d != 1 for d in draws]) < 0.6


def test_replay_herding_keeps_whole_episodes_nearest_the_experiences_mean() -> None:
    """Through the strategy: the kept episodes' mean feature is nearer the experience's
    mean feature than a uniformly random set of as many episodes is, on average."""
    experience = make_experience("object0", 40, seed=3)
    strategy = make_strategy("ReplayHerding", 5, episode_length=T, seed=0)
    assert isinstance(strategy, ReplayHerding)
    strategy.training_data(experience)
    strategy.update(experience)
    (group,) = strategy.memory
    episodes = np.unique(experience.episode[group.rows])
    assert episodes.size == 5 and group.rows.size == 5 * T  # whole episodes
    features = episode_features(experience)
    target = features.mean(0)
    kept = np.linalg.norm(features[episodes].mean(0) - target)
    rng = np.random.default_rng(1)
    uniform = [
        np.linalg.norm(features[rng.permutation(40)[:5]].mean(0) - target) for _ in range(200)
    ]
    assert kept < 0.5 * np.mean(uniform)
