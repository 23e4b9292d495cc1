"""Gymnasium environments of the study, registered as ``wormopt/Earthworm-v0`` (docs/model.md §5) and
``wormopt/EarthwormPlacement-v0`` (docs/model.md §6). Each truncates its own episodes (paper after
``horizon`` periods, placement after N steps, N from the env's own model), so the registrations
carry no time limit. ``gym.make(id, budget=3, mask=[6, 7], n_segments=11)`` takes plain keywords."""

import gymnasium as gym

if "wormopt/Earthworm-v0" not in gym.registry:
    gym.register("wormopt/Earthworm-v0", entry_point="wormopt.env.paper:EarthwormEnv")
    gym.register("wormopt/EarthwormPlacement-v0", entry_point="wormopt.env.placement:PlacementEnv")
