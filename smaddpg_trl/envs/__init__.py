"""The 3D multi-UAV world: `make_env(scenario, num_envs, n_agents, max_agents, device, seed, **overrides)`."""

from __future__ import annotations

import torch

from .config import WorldConfig
from .env import UAVEnv
from .scenarios import SCENARIOS


def available_devices() -> str:
    """The devices this machine can run the world on, for error messages: ``cpu[, cuda:0..n-1]``."""
    return "cpu" + (f", cuda:0..{torch.cuda.device_count() - 1}" if torch.cuda.is_available() else "")


def device_problem(device: str | torch.device) -> str | None:
    """None where ``device`` can hold the world's tensors here, else the name of the error that says it cannot."""
    try:
        torch.empty(0, device=torch.device(device))
    except (RuntimeError, AssertionError, ValueError) as e:
        return e.__class__.__name__
    return None


def make_env(scenario: str, num_envs: int = 1, n_agents: int = 6, max_agents: int = 12,
             device: str | torch.device = "cpu", seed: int = 0, compile: bool | dict = False, **overrides) -> UAVEnv:
    """Build the batched TorchRL env of a scenario (``planning``, ``deception``, ``communication``).

    ``num_envs``: envs stepped together (B); ``n_agents``: active agents per env, of ``max_agents`` slots; ``seed``:
    the env's generator; ``overrides``: `WorldConfig` fields (``dt``, ``n_obstacles``, ...) or the scenario's own
    parameters (``n_landmarks`` for ``communication``); ``compile=True``: the step through `torch.compile` (faster at
    large B once compiled; a dict: Inductor options instead of ``{"cpp_wrapper": True}``). A ``streamed`` world
    compiles its kernels while it is built. A bad value raises a `ValueError` naming it and the allowed values."""
    if scenario not in SCENARIOS:
        raise ValueError(f"unknown scenario {scenario!r}; choose one of {sorted(SCENARIOS)}")
    cls = SCENARIOS[scenario]
    for name, v, lo in (("num_envs", num_envs, 1), ("max_agents", max_agents, 1)):
        if not (isinstance(v, int) and not isinstance(v, bool) and v >= lo):
            raise ValueError(f"{name} must be an integer >= {lo}, got {v!r}")
    if not (isinstance(n_agents, int) and not isinstance(n_agents, bool) and 1 <= n_agents <= max_agents):
        raise ValueError(f"n_agents must be an integer in [1, max_agents={max_agents}], got {n_agents!r}")
    if why := device_problem(device):
        raise ValueError(f"device {device!r} is not available here (available: {available_devices()}; {why})")
    fields = WorldConfig.field_names()
    unknown = [k for k in overrides if k not in fields and k not in cls.extra_defaults]
    if unknown:
        allowed = sorted(fields | set(cls.extra_defaults))
        raise ValueError(f"unknown parameter {unknown[0]!r} for scenario {scenario!r}; allowed: {allowed}")
    kw = {**cls.defaults, **{k: v for k, v in overrides.items() if k in fields}}
    extra = {k: v for k, v in overrides.items() if k not in fields}
    for k in {"arena_center", "arena_half_extent"} & kw.keys():  # (a config file gives lists)
        kw[k] = tuple(float(x) for x in kw[k])
    cfg = WorldConfig(**kw, extra=extra)
    cfg.validate()
    return UAVEnv(cls(cfg, max_agents), cfg, num_envs=num_envs, n_agents=n_agents, device=torch.device(device),
                  seed=seed, compile_physics=compile)


__all__ = ["make_env", "available_devices", "device_problem", "UAVEnv", "WorldConfig", "SCENARIOS"]
