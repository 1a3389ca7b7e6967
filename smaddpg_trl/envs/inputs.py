"""One step's actions and targets, checked and normalised: a missing entry, wrong shape or dtype, NaN / Inf action or
target outside the landmarks raises a `ValueError` naming it. The eager step checks values first (one host sync), the
compiled one inside its graph (`screen`)."""

from __future__ import annotations

import math

import torch
from tensordict import TensorDictBase


def check(env, td: TensorDictBase, values: bool = True) -> tuple[dict, dict]:
    """The step's actions and targets of ``env`` in one dtype, device and layout (the compiled step is specialised on
    them). ``values``: also check that no action is NaN or Inf and every target is a landmark."""
    B, L = env.batch_size[0], env.world.L
    actions, targets = {}, {}
    for g in env.groups:
        a = td.get((g.name, "action"), None)
        if a is None:
            raise ValueError(f"missing action ({g.name!r}, 'action'): expected a float tensor of shape "
                             f"[{B}, {g.size}, {g.action_dim}] in [-1, 1]")
        if tuple(a.shape) != (B, g.size, g.action_dim):
            raise ValueError(f"({g.name!r}, 'action') has shape {list(a.shape)}, expected "
                             f"[{B}, {g.size}, {g.action_dim}]")
        actions[g.name] = a.to(env.device, torch.float32).contiguous()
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
    checks += [(t.amin() < 0) | (t.amax() >= L) for t in targets.values()]
    bad = torch.stack(checks).tolist()
    names = [f"({g.name!r}, 'action') holds NaN or Inf" for g, b in zip(groups, bad) if b]
    names += [f"({name!r}, 'target') must be in [0, {L - 1}]" for name, b in zip(targets, bad[len(actions):]) if b]
    raise ValueError("invalid action: " + "; ".join(names))


def invalid(actions: dict[str, torch.Tensor], targets: dict[str, torch.Tensor], L: int) -> torch.Tensor:
    """Whether some action is NaN or inf or some target outside [0, L), bool []: one min / max (NaN propagates)."""
    lo, hi = torch.aminmax(torch.cat([a.reshape(-1) for a in actions.values()]))
    bad = ~((lo > -math.inf) & (hi < math.inf))
    if targets:
        tlo, thi = torch.aminmax(torch.cat([t.reshape(-1) for t in targets.values()]))
        bad = bad | (tlo < 0) | (thi >= L)
    return bad


def screen(actions: dict, targets: dict, L: int) -> tuple[torch.Tensor, dict, dict]:
    """`invalid` inside the compiled step: the flag [] and safe inputs to run on (`UAVEnv._step` undoes and raises)."""
    bad = invalid(actions, targets, L)
    actions = {k: torch.where(bad, 0.0, a) for k, a in actions.items()}
    targets = {k: t.clamp(0, L - 1) for k, t in targets.items()}
    return bad, actions, targets
