"""Training callbacks: resume points, MCAP metrics, and the progress display.

Training-topic log times are ``timesteps x 1 ms`` (:data:`NS_PER_TIMESTEP`), so Foxglove plots
against timesteps, and a resumed run continues the same clock.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Callable, cast

from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback

from wormopt.mcap import McapLog
from wormopt.mcap.schemas import TOPICS
from wormopt.training import checkpoint

NS_PER_TIMESTEP = 1_000_000


class ResumePoint(BaseCallback):
    """Saves ``checkpoint.pt`` before every rollout; the run can be resumed from the last one.

    ``before_save`` runs first (the training log's flush: every message up to the resume point is on disk
    before the resume point is, so a life killed at any moment loses nothing a resumed life will not redo);
    ``on_saved(timesteps)`` is told of each resume point (the run record keeps the last)."""

    def __init__(
        self,
        run_dir: Path,
        before_save: Callable[[], None] | None = None,
        on_saved: Callable[[int], None] | None = None,
    ) -> None:
        super().__init__()
        self.run_dir = run_dir
        self.before_save, self.on_saved = before_save, on_saved
        self.saved_at = 0  # timesteps of the last resume point

    def _on_training_start(self) -> None:
        self.saved_at = self.num_timesteps

    def _on_rollout_start(self) -> None:
        state = checkpoint.capture(self.model)
        if self.before_save is not None:
            self.before_save()
        checkpoint.save(self.run_dir, state)
        self.saved_at = self.num_timesteps
        if self.on_saved is not None:
            self.on_saved(self.saved_at)

    def _on_step(self) -> bool:
        return True


class McapMetrics(BaseCallback):
    """Writes ``/train/update`` (SB3's train/* metrics of each update) and ``/train/episode``
    (return, length and configuration of every finished episode); tracks the best episode."""

    def __init__(self, log: McapLog) -> None:
        super().__init__()
        self.log = log
        self.best: tuple[float, str] | None = None
        for topic in ("/train/update", "/train/episode"):
            log.register(topic, *TOPICS[topic])

    def _write_update(self) -> None:
        # explained_variance is NaN when every return is equal (one actuator: nothing moves); drop such values
        metrics = {
            k: float(v)
            for k, v in self.model.logger.name_to_value.items()
            if k.startswith("train/") and math.isfinite(v)
        }
        if metrics:
            metrics["train/ent_coef"] = float(cast(PPO, self.model).ent_coef)  # the value this update used
            self.log.write(
                "/train/update",
                self.num_timesteps * NS_PER_TIMESTEP,
                {"timesteps": self.num_timesteps, "update": self.model._n_updates, "metrics": metrics},
            )

    def _on_rollout_start(self) -> None:
        self._write_update()

    def _on_training_end(self) -> None:
        self._write_update()

    def _on_step(self) -> bool:
        for info in self.locals["infos"]:
            episode = info.get("episode")
            if episode is None:
                continue
            self.episode(
                self.num_timesteps * NS_PER_TIMESTEP,
                {
                    "timesteps": self.num_timesteps,
                    "return": float(episode["r"]),
                    "length": int(episode["l"]),
                    "configuration": info["configuration"],
                    "velocity_mps": info.get("velocity"),
                },
            )
        return True

    def episode(self, log_time_ns: int, message: dict) -> None:
        """Log one finished episode."""
        self.log.write("/train/episode", log_time_ns, message)
        self.track(message)

    def track(self, message: dict) -> None:
        """Remember the best episode (also fed the earlier lives' episodes on resume)."""
        if self.best is None or message["return"] > self.best[0]:
            self.best = (message["return"], message["configuration"])


class Progress(BaseCallback):
    """A rich progress bar with the best episode so far (its return and configuration)."""

    def __init__(self, metrics: McapMetrics, total: int, label: str) -> None:
        super().__init__()
        self.metrics, self.total, self.label = metrics, total, label
        self.bar: Any = None

    def _on_training_start(self) -> None:
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn
        from rich.progress import Progress as Bar

        self.bar = Bar(
            TextColumn("{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TimeElapsedColumn(),
            console=Console(stderr=True),
            transient=False,
        )
        self.bar.start()
        self.task = self.bar.add_task(self._describe(), total=self.total, completed=self.num_timesteps)

    def _describe(self) -> str:
        best = self.metrics.best
        return f"{self.label}  best " + ("-" if best is None else f"{best[1]} return {best[0]:.3f}")

    def _on_step(self) -> bool:
        self.bar.update(self.task, completed=self.num_timesteps, description=self._describe())
        return True

    def _on_training_end(self) -> None:
        if self.bar is not None:
            self.bar.stop()


class RegularizerSchedule(BaseCallback):
    """Linear ``ent_coef`` (the regulariser's weight) from ``start`` to ``end`` over the run (PPO reads
    it at every update): wide exploration early, a greedy policy at the end."""

    def __init__(self, start: float, end: float, total: int) -> None:
        super().__init__()
        self.start, self.end, self.total = start, end, total

    def _on_rollout_end(self) -> None:
        done = min(self.num_timesteps / self.total, 1.0)
        cast(PPO, self.model).ent_coef = self.start + (self.end - self.start) * done

    def _on_step(self) -> bool:
        return True
