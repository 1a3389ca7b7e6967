"""Gymnasium ids of the scenarios, ``smaddpg_trl/<Name>-v0`` from each scenario file's name (found without
importing torch: ``import smaddpg_trl`` stays cheap)."""

from __future__ import annotations

import pkgutil
from pathlib import Path

_SCENARIOS = Path(__file__).resolve().parents[1] / "envs" / "scenarios"
SCENARIO_IDS = {m.name: m.name.capitalize() for m in pkgutil.iter_modules([str(_SCENARIOS)]) if m.name != "base"}


def register_envs() -> None:
    import gymnasium as gym

    for scenario, name in SCENARIO_IDS.items():
        env_id = f"smaddpg_trl/{name}-v0"
        if env_id not in gym.registry:
            gym.register(env_id, entry_point="smaddpg_trl.interop.gym:UAVGymEnv", kwargs={"scenario": scenario})
