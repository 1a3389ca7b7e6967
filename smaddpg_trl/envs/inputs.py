"""The env's inputs: one step's actions and targets, checked and normalised (`UAVEnv.step`).

A missing entry, a wrong shape or a wrong dtype raises a `ValueError` naming the entry and what it expects; so does
a NaN or Inf action or a target outside the landmarks. The eager step checks the values before it runs (one host
sync); the compiled step checks them inside its graph (`screen`) and undoes itself on a bad value.
"""

from __future__ import annotations

import math

import torch
from tensordict import TensorDictBase


def check(env, td: TensorDictBase, values: bool = True) -> tuple[dict, dict]:
    """The step's actions and targets of ``env``, one dtype, device and layout (the compiled step is specialised on
    them and, after warm-up, runs without re-checking its guards). ``values``: also check that no action is NaN or Inf
    and every target is a landmark."""
    B, L = env.batch_size[0], env.world.L
    actions = {}
    for g in env.groups:
        a = td.get((g.name, "action"), None)
        if a is None:
            raise ValueError(f"missing action ({g.name!r}, 'action'): expected a float tensor of shape "
                             f"[{B}, {g.size}, {g.action_dim}] in [-1, 1]")
        if tuple(a.shape) != (B, g.size, g.action_dim):
            raise ValueError(f"({g.name!r}, 'action') has shape {list(a.shape)}, expected "
                             f"[{B}, {g.size}, {g.action_dim}]")
        actions[g.name] = a.to(env.device, torch.float32).contiguous()
    targets = {}
    for g in env.groups:
        target = td.get((g.name, "target"), None) if g.personality else None
        if target is None:
            continue
        if tuple(target.shape) != (B, g.size):
            raise ValueError(f"({g.name!r}, 'target') has shape {list(target.shape)}, expected [{B}, {g.size}]")
        if target.dtype.is_floating_point or target.dtype == torch.bool:
            raise ValueError(f"({g.name!r}, 'target') must be an integer tensor, got {target.dtype}")
        targets[g.name] = target.to(env.device, torch.long).contiguous()
    if values and env.cfg.validate_actions and bool(invalid(actions, targets, L)):
        raise_invalid(env.groups, actions, targets, L)
    return actions, targets


def raise_invalid(groups, actions: dict, targets: dict, L: int) -> None:
    """Name the groups whose actions or targets are invalid (the per-group checks run only once a check found one)."""
    checks = [~torch.isfinite(a.abs().amax()) for a in actions.values()]
    for t in targets.values():
        lo, hi = torch.aminmax(t)
        checks.append((lo < 0) | (hi >= L))
    bad = torch.stack(checks).tolist()
    names = [f"({g.name!r}, 'action') holds NaN or Inf" for g, b in zip(groups, bad) if b]
    names += [f"({name!r}, 'target') must be in [0, {L - 1}]" for name, b in zip(targets, bad[len(actions):]) if b]
    raise ValueError("invalid action: " + "; ".join(names))


def invalid(actions: dict[str, torch.Tensor], targets: dict[str, torch.Tensor], L: int) -> torch.Tensor:
    """Whether some action is NaN or inf or some target outside [0, L), a bool tensor []: one min / max over every
    action and one over every target (NaN propagates through both), cheaper than per-group isfinite / any."""
    lo, hi = torch.aminmax(torch.cat([a.reshape(-1) for a in actions.values()]))
    bad = ~((lo > -math.inf) & (hi < math.inf))
    if targets:
        tlo, thi = torch.aminmax(torch.cat([t.reshape(-1) for t in targets.values()]))
        bad = bad | (tlo < 0) | (thi >= L)
    return bad


def screen(actions: dict, targets: dict, L: int) -> tuple[torch.Tensor, dict, dict]:
    """`invalid` inside the compiled step (a host sync less): the flag [] and the inputs the step then runs on — zero
    actions and in-range targets where the flag is set, so that no NaN and no out-of-range index reaches the world's
    ops; `UAVEnv._step` undoes such a step and raises as the eager check does."""
    bad = invalid(actions, targets, L)
    actions = {k: torch.where(bad, 0.0, a) for k, a in actions.items()}
    targets = {k: t.clamp(0, L - 1) for k, t in targets.items()}
    return bad, actions, targets
