"""Shared test helpers: stepping an env with given actions and reading the kinematic state."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
from common import clustered_points  # noqa: E402  (the benchmark's crowded layout; benchmarks/ is not a package)


def actions_for(env, agent_action: torch.Tensor, target: torch.Tensor | None = None):
    """An input TensorDict with the given ("agents","action") and random actions for other groups."""
    td = env.full_action_spec.rand()
    td["agents", "action"] = agent_action
    if target is None:
        del td["agents", "target"]
    else:
        td["agents", "target"] = target
    return td


def check_limits(cfg, p0, v0, p1, v1, active):
    """Assert every limit of eq. 15 and eq. 12 for one step; tensors [B, n, 3], active [B, n]."""
    a = active
    dt = cfg.dt
    # eq. 12, exactly (same float32 arithmetic as the env)
    assert torch.equal(p1[a], (p0 + v1 * dt)[a]), "p_t != p_{t-1} + v_t dt"
    speed = v1.norm(dim=-1)[a]
    assert (speed <= cfg.v_max * (1 + 1e-5)).all(), f"speed {speed.max().item()}"
    acc = ((v1 - v0).norm(dim=-1) / dt)[a]
    assert (acc <= cfg.a_max * (1 + 1e-5)).all(), f"accel {acc.max().item()}"
    z = p1[..., 2][a]
    assert (z >= cfg.h_min - 1e-3).all() and (z <= cfg.h_max + 1e-3).all(), f"altitude {z.min()}..{z.max()}"
    # eq. 13 on consecutive horizontal displacements (= v dt), where both have a heading
    h0, h1 = v0[..., :2], v1[..., :2]
    n0, n1 = h0.norm(dim=-1), h1.norm(dim=-1)
    both = a & (n0 > cfg.heading_eps) & (n1 > cfg.heading_eps)
    cos = ((h0 * h1).sum(-1) / (n0 * n1).clamp_min(1e-12)).clamp(-1, 1)
    theta = torch.arccos(cos)[both]
    assert (theta <= cfg.theta_max + 1e-3).all(), f"turn {math.degrees(theta.max().item())} deg"
    # eq. 14
    climb = v1[..., 2].abs()[a]
    assert (climb <= math.tan(cfg.psi_max) * n1[a] + 1e-4).all(), "climb angle"


def place(env, **positions):
    """Put bodies at given positions (at rest) and return the step outputs there (a TensorDict).

    positions: group name (``agents``, ``adversary``) or ``landmarks`` / ``obstacles`` ->
    tensor [B, n, 3] (n may be smaller than the group: the first n slots are moved).
    """
    w = env.world
    slices = dict(env.group_slice, landmarks=w.landmarks, obstacles=w.obstacles)
    for name, pos in positions.items():
        sl = slices[name]
        idx = list(range(sl.start, sl.start + pos.shape[1]))
        w.p[:, idx] = pos.permute(2, 1, 0).to(w.p)
        w.v[:, idx] = 0.0
    w.geometry()
    return env._pack(env._outputs(rewards=True))


def far_obstacles(env):
    """Obstacle positions far from everything (corners of the task region)."""
    B, O = env.batch_size[0], env.world.O
    return torch.tensor([95.0, 95.0, 195.0]).expand(B, O, 3) - torch.arange(O).view(1, O, 1) * 0.0 + \
        torch.tensor([0.0, -30.0, 0.0]) * torch.arange(O).view(1, O, 1)


GEOMETRY = ("real_collision", "collision_uav", "collision_obstacle", "pseudo_collision", "out_of_range", "neighbours")
"""The world's geometry outputs two neighbour searches are compared on (with `outputs`' extra entries)."""


def layout(w, kind: str, gen: torch.Generator) -> None:
    """Move every body: ``random`` (uniform in the arena), ``clustered`` (tight balls: crowded contact
    forces), ``ties`` (UAVs and landmarks on a coarse lattice: many equal distances), ``outside`` (a third
    of the UAVs beyond the arena's faces)."""
    lo, span = (w.center - w.half).view(3, 1, 1), (2 * w.half).view(3, 1, 1)
    p = lo + span * torch.rand(w.p.shape, generator=gen)
    if kind == "clustered":
        p = clustered_points(w, gen)
    elif kind == "ties":
        p = lo + 20.0 * torch.randint(0, 4, w.p.shape, generator=gen).float()
    elif kind == "outside":
        p[:, : w.U // 3] += span * (1.0 + torch.rand(3, w.U // 3, w.B, generator=gen))
    w.p = p.contiguous()
    w.v = torch.randn(w.v.shape, generator=gen)


def outputs(w) -> dict:
    """Every geometry output of the world's last `geometry` (the flags, gaps, features, nearest target, closest UAV and
    contact force)."""
    from smaddpg_trl.envs.tables import BIG

    o = {k: getattr(w, k).clone() for k in GEOMETRY if k != "neighbours"}
    o["neighbours"] = torch.cat(w.neighbour_parts, 0)
    o["min_gap"] = w.min_gap.clamp(max=0.5 * BIG)
    o["nearest_landmark"] = w.nearest_landmark()
    o["closest_uav"] = w.closest_uav(slice(0, w.U), w.landmarks).clamp(max=BIG)
    o["force"] = w.contact_force()
    return o


def use(w, search) -> None:
    """Search neighbours with ``search`` from now on, recomputing the geometry."""
    w.search = search
    w.geometry()


def compare(w, *searches) -> list[dict]:
    """`outputs` of one state under each of ``searches`` (`use`)."""
    out = []
    for s in searches:
        use(w, s)
        assert (w.dist is None) == (not s.tables)
        out.append(outputs(w))
    return out
