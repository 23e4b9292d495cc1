"""The override reference shown by ``--help``, generated from the schema's dataclasses (cheap to import)."""

from __future__ import annotations

from dataclasses import MISSING, fields, is_dataclass
from enum import Enum
from typing import Any

from wormopt.config.presets import mask_presets
from wormopt.config.schema import WormoptConf


def _segments(masked: tuple[int, ...]) -> str:
    """``{6,7}``; a longer run of consecutive segments as ``{4..8}``."""
    if len(masked) > 3 and masked == tuple(range(masked[0], masked[-1] + 1)):
        return f"{{{masked[0]}..{masked[-1]}}}"
    return "{" + ",".join(map(str, masked)) + "}"


MASKS = (  # the presets of conf/mask, read from their files
    ", ".join(f"{name} {_segments(m)}" if m else name for name, m in mask_presets().items())
    + "; custom: mask.segments=[2,9] (1-based)"
)
PHYSICS = ("dynamics", "gait", "sim")
TRAINING = (*PHYSICS, "env", "reward", "ppo")
RESUME_HELP = (  # the keys are runs/train_task.RESUME_MAY_CHANGE (a test holds them together)
    "resume=RUN_DIR continues a run bit for bit; it may extend ppo.total_timesteps (the regulariser's "
    "schedule then stretches over the new total) and change threads; any other override is refused."
)
NOTES = {
    "gait": "  (dphi null = 2 pi / N)",
    "env": "  (exploring_starts: share of placement episodes begun with one pick)",
    "oracle": "  (limit: configurations enumerated, per shard, before the oracle refuses; store null = "
    "RUNS_ROOT/oracle-store, answer keys by physics, read back by oracle, train, search and report; shards=n "
    "shard=i computes shard i of n (a sweep job); shards=n with shard null merges the n stored shards)",
    "reward": "  (objective: study|speed|cost_of_transport|speed_per_watt|speed_minus_power, weight: its lambda "
    "[m/s per W]; presets reward=energy|speed|cost_of_transport|speed_per_watt)",
}


def _default(f: Any) -> Any:
    value = f.default_factory() if f.default_factory is not MISSING else f.default
    return value.value if isinstance(value, Enum) else value


METHODS = [  # one string per paragraph: Typer rewraps each paragraph, so a sentence split in two would read as two
    "method=ppo|random|greedy|anneal|ga|tpe|exhaustive|nevergrad|ea|poss|block (default ppo: training); "
    "method.max_evaluations=N caps the distinct configurations simulated (presets: 100 random, anneal, ga, tpe; "
    "1000 greedy; 100000 ppo, exhaustive). The baselines of docs/baselines.md: 100 nevergrad, ea, poss; 1000 block.",
    "method.{random.batch_size, anneal.{t_start,t_end,steps}, ga.{pop_size,crossover_prob,mutation_prob,generations,"
    "patience}, tpe.{n_startup_trials,multivariate,patience}, nevergrad.{optimizer,patience,lamarckian}, "
    "ea.{variant,rate,beta,steps,patience}, poss.{iterations,patience}}: see conf/method/*.yaml.",
]


def _section(name: str) -> str:
    section = next(f for f in fields(WormoptConf) if f.name == name)
    flat = []
    for f in fields(_default(section)):
        value = _default(f)
        if is_dataclass(value):  # a nested block (method.ga, ...): name it, its keys are in its preset
            flat.append(f"{f.name}.*")
        else:
            flat.append(f"{f.name}={value}")
    return f"{name}.{{{', '.join(flat)}}}" + NOTES.get(name, "")


def reference(
    examples: list[str], sections: tuple[str, ...] = PHYSICS, extra: tuple[str, ...] = (), methods: bool = False
) -> str:
    """Help epilog: every key of ``sections`` with its default, then ``extra`` paragraphs and the examples.
    Each string is one paragraph, which Typer rewraps; the examples are one ``\\b`` block, kept line by line.
    ``methods`` adds the ``method=...`` keys (search and sweep)."""
    lines = [
        "Overrides (KEY=VALUE, Hydra syntax; defaults are docs/model.md's):",
        *(_section(name) for name in sections),
        "budget=null|k (exactly k active); seed=0; mask=" + MASKS,
        *(METHODS if methods else []),
        "hydra.run.dir=PATH chooses the run directory (default runs/COMMAND/TIME-ID); runs_root=runs holds the index.",
        *extra,
        examples_block(examples),
    ]
    return "\n\n".join(lines)


def examples_block(examples: list[str]) -> str:
    """``Examples:`` and one command a line; click's ``\\b`` marker keeps the block from being rewrapped."""
    return "\b\nExamples:\n" + "\n".join(f"  {e}" for e in examples)
