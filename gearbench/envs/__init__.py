"""Gymnasium environments and crack-growth models.

Importing this package registers ``gearbench/GearInspection-v0``
(:class:`gearbench.envs.gear_inspection.GearInspectionEnv`) and ``gearbench/GearFleet-v0``
(:class:`gearbench.envs.fleet.GearFleetEnv`, vector entry point
:class:`gearbench.envs.vector.GearFleetVectorEnv`) and ``gearbench/GearFleet-v1``
(:class:`gearbench.envs.fleet.GearFleetV1Env`, vector entry point
:class:`gearbench.envs.vector.GearFleetV1VectorEnv`), by string entry points: gymnasium imports a module
only when its environment is made.
"""

from __future__ import annotations

import gymnasium

ENV_ID = "gearbench/GearInspection-v0"
FLEET_ENV_ID = "gearbench/GearFleet-v0"
FLEET_V1_ENV_ID = "gearbench/GearFleet-v1"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="gearbench.envs.gear_inspection:GearInspectionEnv")
if FLEET_ENV_ID not in gymnasium.registry:
    gymnasium.register(id=FLEET_ENV_ID, entry_point="gearbench.envs.fleet:GearFleetEnv",
                       vector_entry_point="gearbench.envs.vector:GearFleetVectorEnv")
if FLEET_V1_ENV_ID not in gymnasium.registry:
    gymnasium.register(id=FLEET_V1_ENV_ID, entry_point="gearbench.envs.fleet:GearFleetV1Env",
                       vector_entry_point="gearbench.envs.vector:GearFleetV1VectorEnv")


def __getattr__(name):
    if name == "GearInspectionEnv":
        from .gear_inspection import GearInspectionEnv
        return GearInspectionEnv
    raise AttributeError(f"module 'gearbench.envs' has no attribute {name!r}")


__all__ = ["ENV_ID", "FLEET_ENV_ID", "FLEET_V1_ENV_ID", "GearInspectionEnv"]
