"""Gymnasium environments of the study, registered as ``wormopt/Earthworm-v0`` (MODEL.md 5) and
``wormopt/EarthwormPlacement-v0`` (MODEL.md 6), with their time limits."""

import gymnasium as gym

HORIZON = 20  # control periods per episode (MODEL.md 5)
N_SEGMENTS = 11

if "wormopt/Earthworm-v0" not in gym.registry:
    gym.register("wormopt/Earthworm-v0", entry_point="wormopt.env.paper:EarthwormEnv", max_episode_steps=HORIZON)
    # k picks end an episode; N steps is a bound no valid episode reaches
    gym.register(
        "wormopt/EarthwormPlacement-v0", entry_point="wormopt.env.placement:PlacementEnv", max_episode_steps=N_SEGMENTS
    )
