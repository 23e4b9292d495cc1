"""The oracle for any N: counts without enumeration, refusal, streaming, shards, and the on-disk store."""

import stat
from math import comb

import numpy as np
import pytest

from wormopt.errors import ConfigError
from wormopt.model.constraint import Constraint
from wormopt.simulator import oracle
from wormopt.simulator.store import OracleStore, physics_key


def test_counts_come_from_binomials_without_enumerating():
    assert Constraint(20).count == 1_048_576
    assert Constraint(11, budget=3, masked=frozenset({6, 7})).count == comb(9, 3)
    assert Constraint(200).count == 2**200
    assert oracle.check_count(Constraint(21)) == 2**21  # the default limit is inclusive


def test_over_the_limit_refuses_in_one_line_with_the_count_and_what_to_use():
    with pytest.raises(ConfigError) as err:
        oracle.check_count(Constraint(200))
    message = str(err.value)
    assert f"{2**200:,}" in message and "search method" in message and "limit of 2,097,152" in message
    assert "\n" not in message
    with pytest.raises(ConfigError, match="limit of 100"):
        oracle.enumerate_velocities(None, Constraint(11, budget=3), limit=100)  # refused before any model is used


def test_streamed_chunks_are_the_enumeration_in_order():
    constraint = Constraint(7, masked=frozenset({3}))
    full = constraint.configurations()
    chunks = list(oracle.iter_configurations(constraint, 0, len(full), chunk=5))
    assert max(len(c) for c in chunks) == 5
    np.testing.assert_array_equal(np.concatenate(chunks), full)
    middle = np.concatenate(list(oracle.iter_configurations(constraint, 13, 41, chunk=4)))
    np.testing.assert_array_equal(middle, full[13:41])


def test_n_20_streams_in_bounded_chunks():
    """The generator never holds more than one chunk: the first chunks of 2^20 configurations come at once."""
    stream = oracle.iter_configurations(Constraint(20), 0, 2**20, chunk=1000)
    first, second = next(stream), next(stream)
    assert first.shape == second.shape == (1000, 20)
    # chunks span numbers of active segments: 1 + 20 + 190 rows with k = 0, 1, 2, then 789 of the 1140 with k = 3
    assert np.bincount(first.sum(axis=1)).tolist() == [1, 20, 190, 789]
    assert np.bincount(second.sum(axis=1)).tolist() == [0, 0, 0, 1140 - 789, 1000 - (1140 - 789)]


def test_merged_shards_equal_the_unsharded_table_bitwise(short_model):
    model = short_model.with_(dynamics={"n_segments": 6})
    constraint = Constraint(6, masked=frozenset({2}))
    whole = oracle.enumerate_velocities(model, constraint, chunk=7)
    shards = [oracle.enumerate_velocities(model, constraint, shard=(i, 3), chunk=7) for i in range(3)]
    assert [len(s) for s in shards] == [10, 11, 11]
    merged = oracle.merge(shards)
    assert merged.config == whole.config
    for name in oracle.COLUMNS[1:]:
        np.testing.assert_array_equal(getattr(merged, name), getattr(whole, name))
    with pytest.raises(ConfigError, match="shard="):
        oracle.enumerate_velocities(model, constraint, shard=(3, 3))


def test_progress_reports_every_chunk(short_model):
    model = short_model.with_(dynamics={"n_segments": 5})
    calls = []
    oracle.enumerate_velocities(model, Constraint(5), chunk=10, progress=lambda *args: calls.append(args))
    assert calls == [(10, 32), (20, 32), (30, 32), (32, 32)]


def test_second_enumeration_of_the_same_physics_reads_the_store(short_model, tmp_path):
    model = short_model.with_(dynamics={"n_segments": 5})
    constraint = Constraint(5, budget=2)
    store = OracleStore(tmp_path / "oracle")
    first = oracle.enumerate_velocities(model, constraint, store=store)
    assert store.simulated == comb(5, 2)
    path = store.path(model, constraint)
    assert stat.S_IMODE(path.stat().st_mode) == 0o644 and not list(path.parent.glob(".*"))  # no temporary file
    # threads and trajectory_hz change no velocity: same key, read back, nothing simulated
    again = oracle.enumerate_velocities(model.with_(sim={"threads": 1, "trajectory_hz": 50.0}), constraint, store=store)
    assert store.simulated == comb(5, 2)
    assert again.config == first.config
    for name in oracle.COLUMNS[1:]:
        np.testing.assert_array_equal(getattr(again, name), getattr(first, name))
    # a parameter that changes a velocity is a new key: simulated again
    oracle.enumerate_velocities(model.with_(dynamics={"masked_as": "passive"}), constraint, store=store)
    assert store.simulated == 2 * comb(5, 2)


def test_physics_key_covers_what_changes_a_velocity_only(short_model):
    key = physics_key(short_model, frozenset())
    assert physics_key(short_model.with_(sim={"threads": 2, "trajectory_hz": 10.0}), frozenset()) == key
    changed = [
        short_model.with_(sim={"dt": 5e-5}),
        short_model.with_(sim={"warmup_cycles": 2}),
        short_model.with_(sim={"measure_cycles": 2}),
        short_model.with_(dynamics={"idle_gain": 0.5}),
        short_model.with_(dynamics={"inactive": "passive"}),
        short_model.with_(gait={"f": 1.0}),
        short_model.with_(gait={"phase": "rank"}),
        short_model.with_(sim={"steady": "detect"}),
    ]
    keys = {physics_key(m, frozenset()) for m in changed} | {physics_key(short_model, frozenset({3}))}
    assert len(keys) == len(changed) + 1 and key not in keys
    # dphi None and its value 2 pi / N are the same physics
    assert physics_key(short_model.with_(gait={"dphi": 2 * np.pi / 11}), frozenset()) == key


@pytest.mark.parametrize("n, budget", [(4, None), (12, 2), (25, 1), (40, 2)])
def test_worms_of_4_to_40_segments_enumerate(short_model, n, budget):
    model = short_model.with_(dynamics={"n_segments": n})
    table = oracle.enumerate_velocities(model, Constraint(n, budget=budget))
    assert len(table) == Constraint(n, budget=budget).count
    assert np.isfinite(table.velocity_mps).all() and np.isfinite(table.power_w).all()
