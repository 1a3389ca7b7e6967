"""The 3D world outside TorchRL: a PettingZoo `ParallelEnv` (`smaddpg_trl.interop.pettingzoo`, extra ``pettingzoo``)
and Gymnasium environments (`smaddpg_trl.interop.gym`), registered as ``smaddpg_trl/<Scenario>-v0`` when
``smaddpg_trl`` is imported (the ids come from the scenario files' names: no torch import)."""

import pkgutil
from pathlib import Path


def register_envs() -> None:
    import gymnasium as gym

    for m in pkgutil.iter_modules([str(Path(__file__).resolve().parents[1] / "envs" / "scenarios")]):
        env_id = f"smaddpg_trl/{m.name.capitalize()}-v0"
        if m.name != "base" and env_id not in gym.registry:
            gym.register(env_id, entry_point="smaddpg_trl.interop.gym:UAVGymEnv", kwargs={"scenario": m.name})
