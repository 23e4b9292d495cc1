"""The override reference shown by ``--help``, generated from the schema's dataclasses (cheap to import)."""

from __future__ import annotations

from dataclasses import fields

from wormopt.model.params import Dynamics, Gait, SimSettings

MASKS = "none, center2 {6,7}, center3 {5,6,7}, center5 {4..8}; custom: mask.segments=[2,9] (1-based)"


def _section(name: str, cls: type) -> str:
    keys = ", ".join(f"{f.name}={f.default}" for f in fields(cls))
    return f"{name}.{{{keys}}}"


METHODS = [
    "method=ppo|random|greedy|anneal|ga|tpe|exhaustive (default ppo: training); method.max_evaluations=N caps the",
    "distinct configurations simulated (presets: 100 random, anneal, ga, tpe; 1000 greedy; 100000 ppo, exhaustive);",
    "method.{random.batch_size, anneal.{t_start,t_end,steps}, ga.{pop_size,crossover_prob,mutation_prob,generations,",
    "patience}, tpe.{n_startup_trials,multivariate,patience}}; see conf/method/*.yaml",
]


def reference(examples: list[str], methods: bool = False) -> str:
    """Help epilog: every key with its default, then examples. Lines are kept apart for Typer's formatter.
    ``methods`` adds the ``method=...`` keys (search and sweep)."""
    lines = [
        "Overrides (KEY=VALUE, Hydra syntax; defaults are MODEL.md's):",
        _section("dynamics", Dynamics),
        _section("gait", Gait) + "  (dphi null = 2 pi / N)",
        _section("sim", SimSettings),
        "budget=null|k (exactly k active); seed=0; mask=" + MASKS,
        *(METHODS if methods else []),
        "hydra.run.dir=PATH chooses the run directory (default runs/COMMAND/TIME-ID).",
        "Examples:",
        *[f"  {e}" for e in examples],
    ]
    return "\n\n".join(lines)
