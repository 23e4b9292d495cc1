"""Training's numbers independent of the host: torch's kernels and the libraries under them are fixed to
code paths that every x86-64 machine with AVX2 runs alike (docs/reproducibility.md).

torch picks its CPU kernels by instruction set (AVX-512, AVX2 or its portable build), MKL picks a matrix
product by processor and cache sizes, oneDNN (torch's convolutions) by instruction set. Each changes the
last bits of a policy update, and PPO grows them into another learned configuration: Table 3 differed
between two AVX2 hosts. Each library reads its variable once, at its first call, not at ``import torch``,
so :func:`pin` only has to run before torch computes anything; ``wormopt/__init__.py`` runs it, so every
entry point (the CLI, sweep workers, tests, ``import wormopt...`` in a script) goes through it.
"""

from __future__ import annotations

import os
import sys
import warnings

# The values every host can run. Measured on an AVX2 host in a tiny training run, each one changes the
# learned weights when varied, except ONEDNN_MAX_CPU_ISA under ppo.policy=mlp (no oneDNN call there).
PINNED = {
    # torch's portable kernels: the vectorised AVX2/AVX-512 ones sum and round in another order
    "ATEN_CPU_CAPABILITY": "default",
    # MKL's one branch documented to give the same results on Intel and other processors (SSE2, no
    # approximate reciprocals); by default MKL dispatches by processor and blocks by cache size
    "MKL_CBWR": "COMPATIBLE",
    # oneDNN's convolutions (ppo.policy=segments) capped at the instruction set every such host has
    "ONEDNN_MAX_CPU_ISA": "AVX2",
}
# Not for the numbers, for the cores: torch's OpenMP threads (GNU's libgomp, read at ``import torch``) spin for a
# while after each parallel region before they sleep, even at one torch thread. A training run calls torch between
# the simulator's steps, so its idle thread held a second core for about 70 % of the run, which in a sweep is the
# other job's core (docs/benchmarks.md). Passive threads sleep at once. A value set in the environment is kept.
IDLE_THREADS = {"OMP_WAIT_POLICY": "PASSIVE"}


def pin() -> None:
    """Set :data:`PINNED` in the environment, over any value the user set: a run must give the numbers the
    committed reports hold on any host. Warns once if torch already computed with its own dispatch."""
    os.environ.update(PINNED)
    for name, value in IDLE_THREADS.items():
        os.environ.setdefault(name, value)
    if "torch" in sys.modules:
        check_torch()


def check_torch() -> None:
    """Warn if torch's kernels were chosen before :func:`pin` (torch imported and used before wormopt)."""
    import torch

    # the capability is fixed at torch's first kernel call; asking fixes it too, to the pinned value if none ran
    capability = torch.backends.cpu.get_cpu_capability()
    if capability != "DEFAULT":
        warnings.warn(
            f"torch ran with its {capability} kernels before wormopt was imported, so training's numbers depend "
            "on this host: import wormopt before torch computes anything (docs/reproducibility.md)",
            RuntimeWarning,
            stacklevel=3,
        )
