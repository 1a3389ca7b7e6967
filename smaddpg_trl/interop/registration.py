"""Gymnasium ids of the scenarios (imports gymnasium only: ``import smaddpg_trl`` stays cheap)."""

from __future__ import annotations

SCENARIO_IDS = {"planning": "Planning", "deception": "Deception", "communication": "Communication"}


def register_envs() -> None:
    import gymnasium as gym

    for scenario, name in SCENARIO_IDS.items():
        env_id = f"smaddpg_trl/{name}-v0"
        if env_id not in gym.registry:
            gym.register(env_id, entry_point="smaddpg_trl.interop.gym:UAVGymEnv", kwargs={"scenario": scenario})
