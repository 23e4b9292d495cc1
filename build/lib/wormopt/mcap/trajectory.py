"""A simulator :class:`~wormopt.simulator.engine.Trajectory` as MCAP messages, and its 3D scene.

Every row of the trajectory becomes one message on each of ``/worm/state``, ``/worm/segments``,
``/worm/forces`` (JSON) and ``/worm/scene`` (a protobuf ``foxglove.SceneUpdate`` with one cube
per segment, for Foxglove's 3D panel). Units are SI: seconds, metres, metres per second, newtons.
"""

from __future__ import annotations

from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

from wormopt.mcap.schemas import PROTOBUF_TOPICS, TOPICS
from wormopt.mcap.writer import McapLog
from wormopt.simulator.engine import Trajectory

WORM_TOPICS = ("/worm/state", "/worm/segments", "/worm/forces", "/worm/scene")
REST_WIDTH = 0.02  # width and height of a segment's cube at rest length [m]
ACTIVE_COLOR = {"r": 1.0, "g": 0.5, "b": 0.1, "a": 1.0}  # orange
INACTIVE_COLOR = {"r": 0.6, "g": 0.6, "b": 0.6, "a": 1.0}  # grey
_COLORS = {True: Color(**ACTIVE_COLOR), False: Color(**INACTIVE_COLOR)}


def scene_update(log_time_ns: int, x: list[float], length: list[float], active: list[bool], L0: float) -> SceneUpdate:
    """A ``foxglove.SceneUpdate`` with one cube per segment, entity ``worm`` in frame ``world``.

    ``x`` (M,) mass positions [m], ``length`` (N,) segment lengths [m], ``active`` (N,), ``L0`` the
    rest length [m]. Segment j spans masses j and j + 1: its cube is centred at their midpoint on
    the x axis, is ``length[j]`` long and ``REST_WIDTH * L0 / length[j]`` wide and high (the model's
    radial factor S, so contracted segments bulge), orange when active and grey when not. The
    entity's timestamp is ``log_time_ns``; its lifetime is zero (it stays until replaced).
    """
    update = SceneUpdate()
    entity = update.entities.add(frame_id="world", id="worm")
    entity.timestamp.FromNanoseconds(log_time_ns)
    for j, (l, on) in enumerate(zip(length, active)):
        width = REST_WIDTH * L0 / l
        # filled in place: about 3x faster than building each cube from nested constructors
        cube = entity.cubes.add()
        cube.pose.position.x = 0.5 * (x[j] + x[j + 1])
        cube.pose.orientation.w = 1.0  # protobuf's default quaternion is all zeros, not the identity
        size = cube.size
        size.x, size.y, size.z = l, width, width
        cube.color.CopyFrom(_COLORS[on])
    return update


def write_trajectory(log: McapLog, traj: Trajectory, L0: float, offset_ns: int = 0) -> int:
    """Register the four ``/worm/*`` topics and log every row of ``traj``; returns messages written.

    Row r is logged at ``offset_ns + round(traj.time[r] * 1e9)`` ns (``t`` in the messages stays the
    simulated time [s]). ``L0`` is the segment rest length [m] that sizes the scene's cubes.
    """
    for topic in WORM_TOPICS[:3]:
        log.register(topic, *TOPICS[topic])
    log.register_protobuf("/worm/scene", PROTOBUF_TOPICS["/worm/scene"])
    active = traj.active.tolist()
    count = 0
    for r in range(traj.time.shape[0]):
        t = float(traj.time[r])
        ns = offset_ns + round(t * 1e9)
        x, v, length = traj.x[r].tolist(), traj.v[r].tolist(), traj.length[r].tolist()
        log.write(
            "/worm/state",
            ns,
            {"t": t, "x": x, "v": v, "centroid_x": float(traj.x[r].mean()), "centroid_v": float(traj.v[r].mean())},
        )
        log.write(
            "/worm/segments",
            ns,
            {"t": t, "length": length, "target": traj.target[r].tolist(), "active": active, "S": traj.S[r].tolist()},
        )
        log.write(
            "/worm/forces",
            ns,
            {
                "t": t,
                "actuator": traj.actuator[r].tolist(),
                "friction": traj.friction[r].tolist(),
                "stick": traj.stick[r].tolist(),
            },
        )
        log.write("/worm/scene", ns, scene_update(ns, x, length, active, L0))
        count += 4
    return count
