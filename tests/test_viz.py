"""Pictures of the gait: kymograph data and pixels, MP4/GIF read-back, frame geometry, unwritable paths."""

from __future__ import annotations

import struct

import matplotlib

matplotlib.use("Agg")
import imageio.v2 as imageio2  # noqa: E402
import imageio.v3 as iio  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib import colormaps  # noqa: E402

from wormopt.errors import ConfigError, WormoptError  # noqa: E402
from wormopt.simulator.engine import Trajectory  # noqa: E402
from wormopt.viz import AnimationError, animate, kymo, kymograph, kymographs, raster, scene, strain  # noqa: E402
from wormopt.viz.animation import frame_rows, gif_bytes, write_mp4  # noqa: E402

L0 = 0.04
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def synthetic(
    ratios=(0.7, 1.3, 1.0), active=(True, False, False), samples: int = 50, rate: float = 100.0, speed: float = 0.1
):
    """A worm of len(ratios) segments with fixed lengths l_j = ratios[j] L0, gliding at ``speed`` [m/s]."""
    n = len(ratios)
    length = np.tile(np.asarray(ratios) * L0, (samples, 1))
    time = np.arange(samples) / rate
    head = speed * time
    x = head[:, None] - np.concatenate([[0.0], np.cumsum(length[0])])[None, :]
    stick = np.zeros((samples, n + 1), dtype=bool)
    stick[:, -1] = True  # the tail mass anchored throughout
    return Trajectory(
        active=np.asarray(active, dtype=bool),
        time=time,
        x=x,
        v=np.full((samples, n + 1), speed),
        length=length,
        target=np.full((samples, n), L0),
        S=L0 / length,
        actuator=np.zeros((samples, n)),
        power=np.zeros((samples, n)),
        friction=np.zeros((samples, n + 1)),
        stick=stick,
    )


def rows_with(image: np.ndarray, color, tol: int = 3, min_count: int = 100) -> np.ndarray:
    """Rows of an RGB(A) image holding at least ``min_count`` pixels within ``tol`` of ``color`` (0..255)."""
    match = np.all(np.abs(image[:, :, :3].astype(int) - np.asarray(color)[None, None, :]) <= tol, axis=2)
    return np.flatnonzero(match.sum(axis=1) >= min_count)


def cmap_rgb(value: float) -> np.ndarray:
    return np.round(np.asarray(colormaps[kymo.STRAIN_CMAP](value)[:3]) * 255).astype(int)


def test_strain_is_length_over_L0_minus_one_and_is_the_plotted_array():
    traj = synthetic()
    np.testing.assert_allclose(strain(traj, L0), traj.length / L0 - 1.0)
    np.testing.assert_allclose(strain(traj, L0)[0], [-0.3, 0.3, 0.0], atol=1e-12)
    fig, (strip, ax) = plt.subplots(1, 2)
    image = kymo.draw(strip, ax, traj, L0, vmax=0.3)
    np.testing.assert_allclose(np.asarray(image.get_array()), strain(traj, L0).T)  # (N, R), head first
    assert image.get_clim() == (-0.3, 0.3)  # diverging scale centred on 0
    left, right, bottom, top = image.get_extent()
    assert (top, bottom) == (0.5, 3.5)  # segment 1 (head) at the top
    assert left == pytest.approx(-0.005) and right == pytest.approx(0.495)  # half a sample beyond each end
    plt.close(fig)


def test_kymograph_png_has_head_row_contracted_on_top_and_active_mark_beside_it(tmp_path):
    # segment 1 contracted (-0.3: the colormap's low end), 2 extended (+0.3: high end), 3 at rest (centre)
    path = kymograph(synthetic(samples=200), L0, tmp_path / "kymograph.png")
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC and data[12:16] == b"IHDR"
    width, height = struct.unpack(">II", data[16:24])
    image = iio.imread(path)
    assert image.shape[:2] == (height, width)  # header and pixels agree
    assert 500 <= width <= 1000 and 250 <= height <= 600  # about 6.4 x 3.4 in at 120 dpi, trimmed
    low, high, mid = rows_with(image, cmap_rgb(0.0)), rows_with(image, cmap_rgb(1.0)), rows_with(image, cmap_rgb(0.5))
    assert low.size > 30 and high.size > 30 and mid.size > 30
    assert abs(low.size - high.size) <= 2 and abs(low.size - mid.size) <= 2  # three equal rows
    assert low.max() < high.min() and high.max() < mid.min()  # head (segment 1) at the top
    orange = rows_with(image, (232, 119, 46), tol=2, min_count=5)  # the active strip marks segment 1 only
    assert orange.size > 0.8 * low.size
    assert set(orange) <= set(range(low.min() - 1, low.max() + 2))


def test_kymograph_marks_masked_segments_dark_in_the_strip(tmp_path):
    traj = synthetic(ratios=(0.7, 1.0, 1.3), active=(True, False, False), samples=200)
    path = kymograph(traj, L0, tmp_path / "kymograph.png", masked=np.array([False, True, False]))
    image = iio.imread(path)
    low, mid, high = rows_with(image, cmap_rgb(0.0)), rows_with(image, cmap_rgb(0.5)), rows_with(image, cmap_rgb(1.0))
    axes = image[low.min() : high.max() + 1]  # the rows of the three segments (the title has dark pixels too)
    dark = rows_with(axes, (0x6F, 0x6F, 0x6F), tol=2, min_count=8) + low.min()  # the masked cell, segment 2
    assert dark.size > 0.6 * mid.size
    assert low.max() < dark.min() and dark.max() < high.min()


def test_kymographs_share_one_colour_scale(tmp_path):
    strong = synthetic(ratios=(0.7, 1.3, 1.0))
    weak = synthetic(ratios=(0.9, 1.1, 1.0))
    assert kymo.strain_limit([strong, weak], L0) == pytest.approx(0.3)
    assert kymo.strain_limit([weak], L0) == pytest.approx(0.1)
    path = kymographs([("strong", strong), ("weak", weak)], L0, tmp_path / "kymographs.png", cols=2)
    assert path.read_bytes()[:8] == PNG_MAGIC
    image = iio.imread(path)
    half = image.shape[1] // 2
    # with one scale the weak panel's +0.1 is a pale red, not the dark red end it would get on its own scale
    assert rows_with(image[:, :half], cmap_rgb(1.0)).size > 20
    assert rows_with(image[:, half:], cmap_rgb(1.0), min_count=20).size == 0
    assert rows_with(image[:, half:], cmap_rgb(0.5 + 0.1 / 0.6), min_count=50).size > 20


def test_last_seconds_keeps_the_final_samples_of_every_field():
    traj = synthetic(samples=50)  # t = 0 .. 0.49 s
    tail = kymo.last_seconds(traj, 0.1)
    np.testing.assert_allclose(tail.time, np.arange(39, 50) / 100.0)
    np.testing.assert_array_equal(tail.x, traj.x[39:])
    np.testing.assert_array_equal(tail.stick, traj.stick[39:])
    np.testing.assert_array_equal(tail.active, traj.active)
    assert kymo.last_seconds(traj, None) is traj


def test_frame_rows_pick_the_samples_at_video_times():
    time = np.arange(50) / 100.0
    np.testing.assert_array_equal(frame_rows(time, fps=50.0, speed=0.5), np.arange(50))
    np.testing.assert_array_equal(frame_rows(time, fps=25.0, speed=1.0), np.arange(0, 50, 4))
    np.testing.assert_array_equal(frame_rows(time, fps=50.0, speed=0.5, max_seconds=0.1), np.arange(11))
    # video times 0, 0.03, 0.06, ... s: the nearest samples, also between samples (0.015 s -> 0.01 s, a tie)
    np.testing.assert_array_equal(frame_rows(time, fps=100.0, speed=3.0)[:4], [0, 3, 6, 9])
    np.testing.assert_array_equal(frame_rows(time, fps=200.0, speed=3.0)[:5], [0, 1, 3, 4, 6])
    np.testing.assert_array_equal(frame_rows(time[:1], fps=50.0, speed=0.5), [0])
    with pytest.raises(ConfigError, match=r"^fps=0\.0 is not allowed") as info:
        frame_rows(time, fps=0.0, speed=1.0)
    assert "\n" not in str(info.value)


def test_camera_keeps_the_centroid_of_a_gliding_worm_centred():
    traj = synthetic(speed=0.1, samples=100)
    left = scene.camera(traj, view_m=0.5, window_s=0.2)
    xc = traj.x.mean(axis=1)
    np.testing.assert_allclose(left + 0.25, xc, atol=1e-12)  # a moving average of a line is the line


def test_frame_draws_active_segment_orange_and_box_heights_follow_S():
    traj = synthetic(ratios=(0.7, 1.0, 1.3), active=(True, False, False))
    lay = scene.layout(3, L0, 480, 160)
    left = -0.1
    frame = scene.render(traj, 0, lay, left, scene.backdrop(lay, traj.active, left, left + lay.view_m))
    assert frame.shape == (160, 480, 3) and frame.dtype == np.uint8
    gy = lay.ground_y
    x = traj.x[0]
    white = raster.as_uint8(scene.BACKGROUND)
    for j, color in enumerate((scene.ACTIVE, scene.IDLE, scene.IDLE)):
        col = int(lay.px((x[j] + x[j + 1]) / 2.0, left))
        height = lay.box_height(traj.S[0, j])
        assert height == pytest.approx(scene.REST_HEIGHT_L0 * L0 * traj.S[0, j] * lay.px_per_m)
        expected = raster.as_uint8(color)
        np.testing.assert_array_equal(frame[int(gy) - 2, col], expected)  # filled down to the ground
        np.testing.assert_array_equal(frame[int(gy - height) + 3, col], expected)  # and up to its height
        np.testing.assert_array_equal(frame[int(gy - height) - 2, col], white)  # and no higher
        below_text = int(scene.TOP_ROOM * lay.s)  # the line of text above is no part of the box
        drawn = np.sum(np.any(frame[below_text : int(gy), col] != white, axis=1))  # box plus its top edge line
        assert abs(drawn - height) <= 1.0
    # the contracted segment (S = 1/0.7) is drawn 1/0.7 times as tall as the one at rest
    assert lay.box_height(traj.S[0, 0]) / lay.box_height(traj.S[0, 1]) == pytest.approx(1 / 0.7)


def test_masked_segment_is_drawn_hatched_between_its_masses():
    traj = synthetic(ratios=(1.0, 1.0, 1.0), active=(True, False, False))
    lay = scene.layout(3, L0, 480, 160)
    left = float(traj.x[0, -1]) - 0.01
    drop = scene.backdrop(lay, traj.active, left, left + lay.view_m, masked=np.array([False, True, False]))
    frame = scene.render(traj, 0, lay, left, drop)
    gy, top = lay.ground_y, lay.ground_y - lay.box_height(1.0)
    c0, c1 = lay.px(traj.x[0, 2], left), lay.px(traj.x[0, 1], left)  # segment 2 spans masses 3 .. 2
    inside = frame[int(top) + 4 : int(gy) - 1, int(c0) + 3 : int(c1) - 2].reshape(-1, 3)
    fill = np.all(inside == raster.as_uint8(scene.MASKED), axis=1).mean()
    stripes = np.all(inside == raster.as_uint8(scene.MASKED_EDGE), axis=1).mean()
    assert 0.6 < fill < 0.9 and 0.1 < stripes < 0.3  # stripes 1.5 of every 7 px (1 + 1/3 px at this size)
    idle = frame[int(top) + 4 : int(gy) - 1, int(lay.px(traj.x[0, 3], left)) + 3].reshape(-1, 3)
    assert np.all(idle == raster.as_uint8(scene.IDLE))  # segment 3 is idle, plain grey


def test_mp4_reads_back_with_its_frame_count_and_size(tmp_path):
    traj = synthetic(samples=50)
    paths = animate(traj, L0, tmp_path / "trajectory.mp4", None, fps=50.0, speed=0.5, size=(320, 80))
    assert paths == [tmp_path / "trajectory.mp4"]
    reader = imageio2.get_reader(paths[0])
    assert reader.get_meta_data()["size"] == (320, 80)
    assert reader.count_frames() == 50  # one frame per sample at half speed
    reader.close()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trajectory.mp4"]  # no temporary file left behind


def test_gif_reads_back_small_with_the_active_colour_in_place(tmp_path):
    traj = synthetic(samples=50, speed=0.0)
    paths = animate(traj, L0, None, tmp_path / "trajectory.gif", gif_fps=12.5, speed=0.5, gif_size=(480, 160))
    data = paths[0].read_bytes()
    assert data[:6] == b"GIF89a" and len(data) <= 2_000_000
    frames = iio.imread(paths[0], index=None)
    assert frames.shape[:3] == (len(frame_rows(traj.time, 12.5, 0.5)), 160, 480) == (13, 160, 480)
    lay = scene.layout(3, L0, 480, 160, max_S=1 / 0.7)  # as animate lays out this trajectory
    left = scene.camera(traj, lay.view_m, 0.75)[0]
    col = int(lay.px((traj.x[0, 0] + traj.x[0, 1]) / 2.0, left))
    np.testing.assert_allclose(frames[-1, int(lay.ground_y) - 3, col, :3], [232, 119, 46], atol=12)


def test_gif_drops_frames_until_it_fits():
    images = [np.random.default_rng(k).integers(0, 256, (64, 64, 3), dtype=np.uint8) for k in range(8)]
    full, fps = gif_bytes(images, 10.0, max_bytes=10**9)
    assert fps == 10.0
    small, fps = gif_bytes(images, 10.0, max_bytes=len(full) // 3)
    assert len(small) <= len(full) // 3 and fps == 2.5  # 8 -> 4 -> 2 frames
    assert len(iio.imread(small, index=None, extension=".gif")) == 2


def test_unwritable_path_raises_animation_error_with_one_line(tmp_path):
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("a file where a folder should be")
    traj = synthetic(samples=10)
    for mp4, gif in ((blocker / "trajectory.mp4", None), (None, blocker / "trajectory.gif")):
        with pytest.raises(AnimationError, match=r"^cannot write animation .*not-a-folder") as info:
            animate(traj, L0, mp4, gif, size=(320, 80), gif_size=(320, 80))
        assert "\n" not in str(info.value) and isinstance(info.value, WormoptError)


def test_missing_ffmpeg_raises_animation_error_and_leaves_no_file(tmp_path, monkeypatch):
    monkeypatch.setenv("IMAGEIO_FFMPEG_EXE", str(tmp_path / "no-ffmpeg-here"))
    frames = [np.zeros((80, 320, 3), dtype=np.uint8)] * 3
    with pytest.raises(AnimationError, match=r"^cannot write animation ") as info:
        write_mp4(tmp_path / "trajectory.mp4", frames, fps=25.0)
    assert "\n" not in str(info.value)
    assert list(tmp_path.iterdir()) == []


def test_without_codec_the_gif_is_still_written_and_the_error_says_which_failed(tmp_path, monkeypatch):
    monkeypatch.setenv("IMAGEIO_FFMPEG_EXE", str(tmp_path / "no-ffmpeg-here"))
    mp4, gif = tmp_path / "trajectory.mp4", tmp_path / "trajectory.gif"
    with pytest.raises(AnimationError, match=r"^cannot write animation .*trajectory\.mp4") as info:
        animate(synthetic(samples=10), L0, mp4, gif, size=(320, 80), gif_size=(320, 80))
    assert info.value.written == [gif] and "\n" not in str(info.value)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trajectory.gif"]
    assert gif.read_bytes()[:6] == b"GIF89a"


def test_disk_full_while_writing_the_gif_is_an_animation_error(tmp_path, monkeypatch):
    import errno

    def full(*_):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr("wormopt.viz.animation.write_atomic", full)
    with pytest.raises(AnimationError, match=r"^cannot write animation .*No space left on device$"):
        animate(synthetic(samples=10), L0, None, tmp_path / "trajectory.gif", gif_size=(320, 80))


def test_a_drawing_error_is_not_disguised_as_an_animation_error(tmp_path):
    def broken():
        yield np.zeros((80, 320, 3), dtype=np.uint8)
        raise ValueError("bug in a frame")

    with pytest.raises(ValueError, match="^bug in a frame$"):
        write_mp4(tmp_path / "trajectory.mp4", broken(), fps=25.0)
    assert list(tmp_path.iterdir()) == []


def test_odd_frame_size_is_a_config_error_naming_the_key():
    with pytest.raises(ConfigError, match=r"^size=\(961, 240\) is not allowed: width and height must be even"):
        animate(synthetic(samples=10), L0, None, None, size=(961, 240))
