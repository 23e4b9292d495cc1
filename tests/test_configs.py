"""The packed configuration column: it behaves as the list of strings it replaces, at ceil(N/8) bytes a row; the
store keeps every column bitwise; a merge into one allocation equals the concatenation; lookups need no dict."""

import numpy as np
import pytest

from wormopt.model import configuration
from wormopt.model.constraint import Constraint
from wormopt.model.params import WormModel
from wormopt.report.local_optima import _codes
from wormopt.simulator import oracle, store
from wormopt.simulator.configs import Configurations
from wormopt.simulator.oracle import OracleTable
from wormopt.simulator.store import OracleStore

CONSTRAINTS = [Constraint(4), Constraint(11, masked=frozenset({6, 7})), Constraint(40, 2), Constraint(100, 1)]


def strings_of(constraint: Constraint) -> tuple[np.ndarray, list[str]]:
    """The constraint's enumeration, boolean (R, N), and its rows as configuration.format strings."""
    active = np.concatenate(list(oracle.iter_configurations(constraint, 0, constraint.count)))
    return active, [configuration.format(row) for row in active]


def fabricated(constraint: Constraint, seed: int) -> OracleTable:
    """A table of the constraint's enumeration with seeded random numbers (NaN COT where v <= 0)."""
    active, _ = strings_of(constraint)
    rng = np.random.default_rng(seed)
    v, p = rng.normal(0.05, 0.05, len(active)), rng.uniform(0.0, 2.0, len(active))
    cot = np.where(v > 0, p / np.where(v > 0, v, 1.0), np.nan)
    return OracleTable(
        Configurations.from_active(active), active.sum(axis=1), v, rng.uniform(0, 1e-3, len(v)), p, 1.5 * p, cot
    )


@pytest.mark.parametrize("constraint", CONSTRAINTS, ids=lambda c: f"n{c.n_segments}-{c.label}")
def test_the_packed_column_behaves_as_its_list_of_strings(constraint):
    active, strings = strings_of(constraint)
    c = Configurations.from_active(active)
    n, rows = constraint.n_segments, len(strings)
    assert len(c) == rows and c.n_segments == n
    assert c.bits.dtype == np.uint8 and c.bits.shape == (rows, (n + 7) // 8)
    assert c.bits.nbytes == rows * ((n + 7) // 8)  # 1, 2, 5 and 13 bytes a row
    assert list(c) == strings and c == strings and strings == c  # iteration, both ways of ==
    assert [c[i] for i in range(rows)] == strings and c[-1] == strings[-1] and c[-rows] == strings[0]
    with pytest.raises(IndexError):
        c[rows]
    for part in (slice(1, 7), slice(None, None, 3), slice(-5, None), slice(4, 2)):
        assert isinstance(c[part], Configurations) and list(c[part]) == strings[part]
    picks = np.array([rows - 1, 0, rows // 2, 0])
    assert list(c[picks]) == [strings[i] for i in picks] and list(c[[2, 1]]) == [strings[2], strings[1]]
    np.testing.assert_array_equal(c.active(), active)
    # index and in, on every row: the first equal row, as list.index
    assert [c.index(s) for s in strings] == list(range(rows))
    assert all(s in c for s in strings)
    assert c.index(strings[3], 2) == 3 and c.index(strings[-1], -2) == rows - 1
    with pytest.raises(ValueError):
        c.index(strings[1], 2)
    absent = "X" * n if constraint.budget is not None or constraint.masked else None
    for other in [absent, "X" * (n + 1), "." * (n - 1) + "o", 7]:
        if other is not None:
            assert other not in c and c.find(other) == -1  # absent, too long, a foreign character, no string
    with pytest.raises(ValueError, match="is not in the configurations"):
        c.index("X" * (n + 1))
    assert Configurations.from_strings(strings) == c and Configurations.concat([c[:3], c[3:]]) == c


def test_strings_of_another_length_or_alphabet_are_refused():
    with pytest.raises(ValueError, match="of 3 segments"):
        Configurations.from_strings(["X..", "X."])
    with pytest.raises(ValueError, match="strings of 'X' and '.'"):
        Configurations.from_strings(["X..", "X-."])
    with pytest.raises(ValueError, match="not packed configurations of 11"):
        Configurations(np.zeros((4, 1), dtype=np.uint8), 11)
    assert len(Configurations.from_strings([], 11)) == 0 and Configurations.empty(11).bits.shape == (0, 2)


def test_a_table_given_strings_packs_them_and_its_csv_formats_each_row_as_configuration_format():
    table = fabricated(Constraint(11, 3), seed=1)
    listed = OracleTable(list(table.config), *(getattr(table, name) for name in oracle.COLUMNS[1:]))
    assert isinstance(listed.config, Configurations) and listed.config == table.config
    lines = "".join(table.csv_blocks(rows=50)).splitlines()
    assert lines[0] == ",".join(oracle.COLUMNS) and len(lines) == 1 + 165
    assert [line.split(",")[0] for line in lines[1:]] == [configuration.format(r) for r in table.config.active()]
    assert table.to_frame()["config"].tolist() == list(table.config)


@pytest.mark.parametrize("constraint", [Constraint(11), Constraint(40, 2)], ids=["n11", "n40-budget2"])
def test_a_store_round_trip_keeps_every_column_bitwise_and_stores_bits_only(tmp_path, constraint):
    n = constraint.n_segments
    model = WormModel().with_(dynamics={"n_segments": n})
    table = fabricated(constraint, seed=n)
    root = OracleStore(tmp_path)
    path = root.save(table, model, constraint)
    back = root.load(model, constraint)
    assert back is not None and len(back) == len(table)
    assert back.config.bits.tobytes() == table.config.bits.tobytes() and back.config.n_segments == n
    for name in oracle.COLUMNS[1:]:
        a, b = getattr(back, name), getattr(table, name)
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), name  # NaN included
    with np.load(path) as data:
        assert sorted(data.files) == sorted(["config_bits", *oracle.COLUMNS[1:]])
        assert data["config_bits"].dtype == np.uint8 and data["config_bits"].shape == (len(table), (n + 7) // 8)


def test_the_store_format_is_in_the_key(monkeypatch):
    model = WormModel()
    key = store.physics_key(model, frozenset())
    assert store.FORMAT == 2
    monkeypatch.setattr(store, "FORMAT", 1)
    assert store.physics_key(model, frozenset()) != key  # an entry of the string format is not found


def test_a_merge_into_one_allocation_equals_the_concatenation_bitwise():
    whole = fabricated(Constraint(9, masked=frozenset({3})), seed=3)
    cuts = [0, 0, 100, 101, 256]  # an empty shard first, then 100, 1 and 155 rows
    shards = [whole.take(np.arange(a, b)) for a, b in zip(cuts, cuts[1:])]
    for merged in (oracle.merge(shards), oracle.merge(iter(shards), rows=256)):
        assert merged.config.bits.tobytes() == whole.config.bits.tobytes()
        for name in oracle.COLUMNS[1:]:
            assert getattr(merged, name).tobytes() == getattr(whole, name).tobytes(), name
    with pytest.raises(ValueError, match="255 rows merged, expected 256"):
        oracle.merge(shards[:-1] + [shards[-1].take(np.arange(154))], rows=256)
    with pytest.raises(ValueError, match="257 rows or more"):
        oracle.merge(shards + [shards[2]], rows=256)


def test_row_lookups_and_the_velocity_map_agree_with_the_dict_of_every_row():
    table = fabricated(Constraint(11), seed=11)
    every = table.velocities()
    assert len(every) == 2048
    assert all(table.velocity(c) == v and table.velocity_mps[table.row(c)] == v for c, v in list(every.items())[::97])
    lookup = table.velocity_map()
    assert len(lookup) == 2048 and list(lookup) == list(every)
    assert all(lookup[c] == v for c, v in list(every.items())[::61]) and "X" * 12 not in lookup
    with pytest.raises(KeyError):
        lookup["X" * 12]
    lookup["X" * 12] = 0.5  # a configuration the table lacks is kept beside it
    lookup.setdefault("XXXXX......", 9.0)  # a row of the table keeps its velocity
    lookup["XXXXX......"] = every["XXXXX......"]  # the same number: accepted, changes nothing
    assert lookup["X" * 12] == 0.5 and lookup["XXXXX......"] == every["XXXXX......"] and len(lookup) == 2049
    with pytest.raises(ValueError, match="is in the oracle's table"):
        lookup["XXXXX......"] = 9.0


@pytest.mark.parametrize("constraint", [Constraint(11), Constraint(40, 2)], ids=["n11", "n40-budget2"])
def test_local_optima_codes_of_the_packed_column_equal_those_of_its_strings(constraint):
    active, strings = strings_of(constraint)
    packed = _codes(Configurations.from_active(active))
    np.testing.assert_array_equal(packed, _codes(strings))
    np.testing.assert_array_equal(packed, active.astype(np.int64) @ (np.int64(1) << np.arange(constraint.n_segments)))


def test_strings_are_formatted_block_by_block_across_block_edges(monkeypatch):
    active, strings = strings_of(Constraint(11, 4))
    c = Configurations.from_active(active)
    monkeypatch.setattr("wormopt.simulator.configs.BLOCK_ROWS", 7)  # 330 rows: 47 whole blocks and one of 1
    assert list(c) == strings and c.strings() == strings
    assert c.strings(5, 30) == strings[5:30] and c.strings(-3) == strings[-3:] and c.strings(40, 20) == []
