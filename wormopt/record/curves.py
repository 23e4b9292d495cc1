"""The anytime curves a run writes beside its record: their file names and columns, one definition for the
search and training runs that write them and the report that reads them (plain Python: cheap to import)."""

from __future__ import annotations

ANYTIME_FILE = "anytime.csv"  # every method: the best so far against evaluations, cycles and wall time
SIMULATED_FILE = "anytime_simulated.csv"  # placement training: the best configuration simulated for a reward
FRONT_FILE = "front.csv"  # method=poss: the best configuration of every size

ANYTIME_COLUMNS = ["evaluations", "cycles", "wall_s", "best_velocity_mps", "best_config"]  # training's curves
SEARCH_ANYTIME_COLUMNS = [*ANYTIME_COLUMNS, "best_score"]  # a search's anytime.csv: the objective's score too
FRONT_COLUMNS = ["budget", "config", "velocity_mps", "score", "pareto"]  # front.csv: every size's best
