"""Settings the tests share: a tiny training run (a few updates of a small problem, seconds on one core)."""

from pathlib import Path

SHORT = ["sim.warmup_cycles=1", "sim.measure_cycles=1"]  # two gait cycles per configuration
TINY = [
    *SHORT,
    "env.n_envs=4",
    "env.horizon=4",
    "ppo.n_steps=8",
    "ppo.batch_size=16",
    "ppo.n_epochs=2",
    "ppo.total_timesteps=96",
]  # 3 updates of 4 envs x 8 steps
ONE_UPDATE = [*TINY, "ppo.total_timesteps=32"]  # where only that a run finishes matters
# a sweep's jobs in the test's process, one after another: for tests of what the jobs do and record, not of the
# launcher (test_sweep and test_preemption keep joblib's and submitit's workers); no worker processes to start
BASIC = "hydra/launcher=basic"


def train_tiny(tmp_path: Path, name: str, *overrides: str, callbacks=()) -> dict:
    """A TINY training run in ``tmp_path / name``; returns its record as result.json has it (flat)."""
    from wormopt.config.compose import compose
    from wormopt.runs import train_task

    return train_task.run(compose([*TINY, *overrides]), tmp_path / name, callbacks=callbacks, progress=False).to_json()


def interrupt_at(n: int):
    """A callback that raises Ctrl-C as the n-th rollout starts (after that rollout's resume point is saved)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class InterruptAt(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.seen = 0

        def _on_rollout_start(self) -> None:
            self.seen += 1
            if self.seen == n:
                raise KeyboardInterrupt

        def _on_step(self) -> bool:
            return True

    return InterruptAt()
