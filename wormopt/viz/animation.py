"""The worm crawling: an MP4 (H.264 through imageio's bundled ffmpeg) and a small GIF (Pillow).

Frames are drawn straight into numpy arrays (see :mod:`wormopt.viz.scene`), not through matplotlib, so a default
trajectory (10 gait cycles at 100 Hz, 750 samples) animates in a few seconds. Video time runs at ``speed`` times
simulated time; each video frame shows the recorded sample nearest to its simulated time (no interpolation).
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from wormopt.atomic import atomic_path, write_atomic
from wormopt.errors import ConfigError, WormoptError
from wormopt.simulator.engine import Trajectory
from wormopt.viz import scene

GIF_MAX_BYTES = 2_000_000  # the GIF drops every other frame until it fits


class AnimationError(WormoptError):
    """An animation that cannot be written (codec missing, disk full, folder not writable); the run goes on.

    ``written`` holds the paths that were written all the same (e.g. the GIF when the MP4 had no codec).
    """

    def __init__(self, message: str, written: list[Path] | None = None) -> None:
        super().__init__(message)
        self.written = list(written or [])


def frame_rows(time: np.ndarray, fps: float, speed: float, max_seconds: float | None = None) -> np.ndarray:
    """Indices of the samples shown by a video at ``fps`` frames per second playing ``speed`` simulated seconds
    per second, from the first sample to the last (or to ``max_seconds`` after the first); (F,) int."""
    for key, value in (("fps", fps), ("speed", speed)):
        if not (np.isfinite(value) and value > 0):
            raise ConfigError(f"{key}={value!r} is not allowed: the animation needs a finite number > 0")
    if max_seconds is not None and not (np.isfinite(max_seconds) and max_seconds > 0):
        raise ConfigError(f"max_seconds={max_seconds!r} is not allowed: a finite number > 0, or None for all")
    if time.size == 0:
        raise ValueError("cannot animate an empty trajectory")
    end = time[-1] if max_seconds is None else min(time[-1], time[0] + max_seconds)
    shown = np.arange(time[0], end + 1e-9, speed / fps)
    if time.size == 1:
        return np.zeros(shown.size, dtype=np.int64)
    after = np.clip(np.searchsorted(time, shown), 1, time.size - 1)
    nearer_before = shown - time[after - 1] <= time[after] - shown + 1e-12  # ties go to the earlier sample
    return np.where(nearer_before, after - 1, after)


def frames(
    traj: Trajectory,
    L0: float,
    rows: np.ndarray,
    width: int,
    height: int,
    camera_window: float,
    masked: np.ndarray | None = None,
):
    """Yield the (height, width, 3) uint8 frames of the samples ``rows``."""
    lay = scene.layout(traj.length.shape[1], L0, width, height, max_S=max(1.0, float(np.max(traj.S))))
    left = scene.camera(traj, lay.view_m, camera_window)
    drop = scene.backdrop(lay, traj.active, float(left[rows].min()), float(left[rows].max()) + lay.view_m, masked)
    for r in rows:
        yield scene.render(traj, int(r), lay, float(left[r]), drop)


def _one_line(err: BaseException) -> str:
    lines = [line.strip() for line in str(err).splitlines() if line.strip()]
    return (lines[0] if lines else type(err).__name__)[:200]


def check_size(key: str, size: tuple[int, int]) -> tuple[int, int]:
    """(width, height) in pixels, both even (H.264 in yuv420p needs it) and at least 32."""
    width, height = size
    if not all(isinstance(v, (int, np.integer)) and v >= 32 and v % 2 == 0 for v in (width, height)):
        raise ConfigError(f"{key}={tuple(size)!r} is not allowed: width and height must be even integers >= 32")
    return int(width), int(height)


def write_mp4(path: Path, images, fps: float) -> Path:
    """Encode uint8 RGB frames of even width and height as H.264 (yuv420p: plays everywhere) at ``fps``;
    atomically. Raises :class:`AnimationError` if ffmpeg is missing or the write fails."""
    path = Path(path)
    try:
        import imageio.v2 as imageio

        with atomic_path(path) as tmp:
            writer = imageio.get_writer(
                tmp,
                format="FFMPEG",
                mode="I",
                fps=fps,
                codec="libx264",
                pixelformat="yuv420p",
                quality=None,
                macro_block_size=2,  # no rescaling: sizes are even (check_size)
                ffmpeg_log_level="error",
                # veryfast with the cheapest motion search: half the encoding time for a few % more bytes
                output_params=["-preset", "veryfast", "-crf", "23", "-x264-params", "subme=1:me=dia:ref=1:bframes=0"],
            )
            try:
                for image in _rendered(images):
                    writer.append_data(image)
            finally:
                writer.close()
    except _RenderingFailed as err:
        cause = err.__cause__
        assert cause is not None
        raise cause from None  # a bug in drawing, not a file that cannot be written: keep its traceback
    except (OSError, RuntimeError, ValueError, ImportError) as err:
        raise AnimationError(f"cannot write animation {path}: {_one_line(err)}") from err
    return path


class _RenderingFailed(Exception):
    """Carries an error raised while drawing a frame past the handlers meant for the writer."""


def _rendered(images):
    iterator = iter(images)
    while True:
        try:
            image = next(iterator)
        except StopIteration:
            return
        except Exception as err:
            raise _RenderingFailed() from err
        yield image


def gif_bytes(images: list[np.ndarray], fps: float, max_bytes: int = GIF_MAX_BYTES) -> tuple[bytes, float]:
    """A looping GIF of uint8 RGB frames on one shared palette; while it is larger than ``max_bytes`` every other
    frame is dropped (halving the frame rate). Returns the bytes and the frame rate used."""
    from PIL import Image

    if not images:
        raise ValueError("a GIF needs at least one frame")
    sample = np.concatenate([images[k] for k in np.linspace(0, len(images) - 1, 5).astype(int)], axis=0)
    palette = Image.fromarray(sample).quantize(colors=64, method=Image.Quantize.MEDIANCUT)
    indexed = [Image.fromarray(image).quantize(palette=palette, dither=Image.Dither.NONE) for image in images]
    while True:
        buffer = io.BytesIO()
        delay = int(round(1000.0 / fps / 10.0)) * 10  # GIF delays are whole centiseconds
        indexed[0].save(buffer, format="GIF", save_all=True, append_images=indexed[1:], duration=delay, loop=0)
        if buffer.tell() <= max_bytes or len(indexed) < 2:
            return buffer.getvalue(), fps
        indexed, fps = indexed[::2], fps / 2.0


def animate(
    traj: Trajectory,
    L0: float,
    mp4_path: Path | None,
    gif_path: Path | None,
    fps: float = 50.0,
    speed: float = 0.5,
    max_seconds: float | None = None,
    size: tuple[int, int] = (960, 240),
    gif_fps: float = 12.5,
    gif_size: tuple[int, int] = (640, 160),
    camera_window: float = 0.75,
    masked: np.ndarray | None = None,
) -> list[Path]:
    """Write the crawling worm as an MP4 at ``mp4_path`` and a small GIF at ``gif_path`` (either may be None);
    returns the paths written.

    ``L0`` segment rest length [m]; video plays ``speed`` simulated seconds per second (0.5: slow motion) at
    ``fps`` (MP4) and ``gif_fps`` (GIF); ``max_seconds`` limits the simulated time shown (from the start);
    ``size`` / ``gif_size`` are (width, height) in pixels, even; ``camera_window`` [s] is
    the span over which the camera averages the centroid (about one gait period); ``masked`` (N,) bool marks
    unavailable segments (drawn hatched; the simulator's ``masked``). Raises :class:`AnimationError`
    (one line; its ``written`` lists the files that were written) when a file cannot be written, after trying
    the other, so that the caller can warn and keep the rest of the run.
    """
    size, gif_size = check_size("size", size), check_size("gif_size", gif_size)
    written: list[Path] = []
    failures: list[str] = []
    if mp4_path is not None:
        rows = frame_rows(traj.time, fps, speed, max_seconds)
        try:
            written.append(write_mp4(mp4_path, frames(traj, L0, rows, *size, camera_window, masked), fps))
        except AnimationError as err:
            failures.append(str(err))  # the GIF needs no codec: still try it
    if gif_path is not None:
        rows = frame_rows(traj.time, gif_fps, speed, max_seconds)
        images = list(frames(traj, L0, rows, *gif_size, camera_window, masked))
        try:
            data, _ = gif_bytes(images, gif_fps)
            written.append(write_atomic(Path(gif_path), data))
        except (OSError, ValueError, ImportError) as err:
            failures.append(f"cannot write animation {gif_path}: {_one_line(err)}")
    if failures:
        raise AnimationError("; ".join(failures), written)
    return written
