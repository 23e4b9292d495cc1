"""The speed-energy front: a hand-made table's known front, Table 3's energy columns, pareto.csv and pareto.png."""

import struct

import numpy as np
import pandas as pd
import pytest

from wormopt.model.constraint import Constraint
from wormopt.model.objective import cost_of_transport
from wormopt.model.params import WormModel
from wormopt.report import pareto
from wormopt.simulator import oracle
from wormopt.simulator.oracle import OracleTable

# three segments, every configuration, by hand: velocity [m/s] and P+ [W]
HAND = {
    "...": (0.0, 0.0),  # standing still costs nothing: on the front
    "X..": (0.01, 0.10),  # as much power as .X. and slower: dominated
    ".X.": (0.02, 0.10),
    "..X": (-0.005, 0.05),  # backwards: dominated by standing still
    "XX.": (0.05, 0.30),
    "X.X": (0.05, 0.30),  # the same point as XX.: both kept
    ".XX": (0.04, 0.35),  # slower and costlier than XX.: dominated
    "XXX": (0.08, 0.50),
}
FRONT = ["...", ".X.", "XX.", "X.X", "XXX"]  # by rising power
MG = 4 * 0.07 * 9.8  # M g of four masses [N]


def hand_table() -> OracleTable:
    v = np.array([x[0] for x in HAND.values()])
    p = np.array([x[1] for x in HAND.values()])
    n = np.array([c.count("X") for c in HAND])
    cot = cost_of_transport(p, v, 4 * 0.07, 9.8)
    return OracleTable(list(HAND), n, v, np.zeros(len(v)), p, p, cot)


def test_the_front_of_a_hand_made_table_is_the_known_one():
    table = hand_table()
    on = pareto.nondominated(table.velocity_mps, table.power_w)
    assert [c for c, o in zip(table.config, on) if o] == ["...", ".X.", "XX.", "X.X", "XXX"]
    rows = pareto.front_rows({"full": table, "budget=2": pareto.subset(table, Constraint(3, 2))})
    assert list(rows.columns) == pareto.FRONT_COLUMNS
    assert rows[rows["constraint"] == "full"]["config"].tolist() == FRONT
    assert rows[rows["constraint"] == "budget=2"]["config"].tolist() == ["XX.", "X.X"]  # .XX is dominated


def test_table3_gains_the_fastest_and_the_cheapest_per_metre_side_by_side():
    table = hand_table()
    tables = {"full": table, "budget=1": pareto.subset(table, Constraint(3, 1))}
    t3 = pd.DataFrame(
        {
            "actuators": [1, 3],
            "budget": [1, np.nan],
            "masked": [(), ()],
            "oracle_config": [".X.", "XXX"],
            "oracle_velocity_mps": [0.02, 0.08],
            "study_pattern": ["", ""],
        }
    )
    out = pareto.with_energy(t3, tables, 3)
    at = list(out.columns).index("oracle_velocity_mps")
    assert list(out.columns)[at + 1 : at + 7] == pareto.ENERGY_COLUMNS and out.columns[-1] == "study_pattern"
    one, full = out.iloc[0], out.iloc[1]
    assert (one["oracle_power_w"], one["oracle_cost_of_transport"]) == (0.10, pytest.approx(0.10 / (MG * 0.02)))
    # budget 1: ..X does not advance and X.. costs twice as much per metre as .X.
    assert one["cheapest_config"] == ".X." and one["cheapest_cost_of_transport"] == pytest.approx(0.10 / (MG * 0.02))
    # all configurations: COT 1.82 (.X.) < 2.19 (XX.) < 2.28 (XXX) < 3.19 (.XX) < 3.64 (X..)
    assert (full["cheapest_config"], full["cheapest_velocity_mps"], full["cheapest_power_w"]) == (".X.", 0.02, 0.10)
    assert full["oracle_cost_of_transport"] == pytest.approx(0.50 / (MG * 0.08))


def test_pareto_csv_reads_back_and_the_png_has_its_size(tmp_path):
    table = hand_table()
    t3 = pd.DataFrame({"learned_config": [".X.", None]})
    written = pareto.write({"full": table}, t3, tmp_path)
    assert [p.name for p in written] == ["pareto.csv", "pareto.png"]
    back = pd.read_csv(tmp_path / "pareto.csv", dtype={"config": str})
    assert back["config"].tolist() == FRONT and back["n_active"].tolist() == [0, 1, 2, 2, 3]
    assert back["velocity_mps"].tolist() == [HAND[c][0] for c in FRONT]
    assert back["power_w"].tolist() == [HAND[c][1] for c in FRONT]
    assert np.isnan(back["cost_of_transport"][0]) and back["cost_of_transport"][4] == pytest.approx(0.5 / (MG * 0.08))
    png = (tmp_path / "pareto.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = struct.unpack(">II", png[16:24])  # the IHDR chunk
    assert (width, height) == (800, 550)
    assert pareto.write({}, t3, tmp_path / "none") == []  # runs of different physics: no front


def test_constraint_tables_are_subsets_of_the_full_table_equal_to_their_own_oracle():
    model = WormModel().with_(dynamics={"n_segments": 4}, sim={"warmup_cycles": 1, "measure_cycles": 1})
    constraints = [Constraint(4, 2), Constraint(4, None, frozenset({2})), Constraint(4)]
    tables = pareto.constraint_tables(model, constraints)
    assert list(tables) == ["budget=2", "mask=2", "full"] and len(tables["full"]) == 16
    for c in constraints:
        own = oracle.enumerate_velocities(model, c)  # a masked segment is simulated exactly as an idle one
        assert tables[c.label].config == own.config
        assert tables[c.label].velocity_mps.tolist() == own.velocity_mps.tolist()
        assert tables[c.label].power_w.tolist() == own.power_w.tolist()
