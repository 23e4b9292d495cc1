"""How wormopt runs torch (training, pretraining, a pretrained policy's design): on ``ppo.torch_threads`` threads,
without torch.distributions' argument checks."""

from __future__ import annotations


def prepare_torch(threads: int) -> None:
    """Set torch's threads and turn off its distributions' argument checks, for the whole process.

    torch.distributions checks every distribution's arguments by default (Python without ``-O``); masked PPO builds a
    Categorical per action dimension at every step and minibatch, and the checks were about a quarter of a study
    training run (cProfile of ``wormopt train mask=center5``: ``Categorical.__init__`` 22.5 s of 86.7 s). A check
    only raises, it changes no number: the run's weights are bitwise those with the checks on."""
    import torch as th

    th.set_num_threads(threads)
    th.distributions.Distribution.set_default_validate_args(False)
