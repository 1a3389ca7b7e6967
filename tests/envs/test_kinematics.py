"""The flight model: eqs. 11–15 hold at every step for every active UAV, whatever is commanded."""

from __future__ import annotations

import math

import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smaddpg_trl.envs import make_env
from smaddpg_trl.envs.kinematics import Limits, feasible, project

from .helpers import actions_for, check_limits

LIM = Limits(dt=1.0, v_max=10.0, a_max=3.0, h_min=100.0, h_max=300.0,
             cos_theta=math.cos(math.radians(60)), tan_psi=math.tan(math.radians(45)), heading_eps=1e-3)


def advance(p: torch.Tensor, v: torch.Tensor, a_cmd: torch.Tensor, lim: Limits):
    """One step of eqs. 11–12 under eq. 15, as `World.step` takes it: (p_t, v_t), p_t = p_{t-1} + v_t·dt."""
    v_new = project(p[2], v, a_cmd, lim)
    return p + v_new * lim.dt, v_new


def test_from_rest_accelerates_at_a_max_horizontally():
    p = torch.tensor([[0.0], [0.0], [150.0]])
    v = torch.zeros(3, 1)
    _, v1 = advance(p, v, torch.tensor([[100.0], [0.0], [0.0]]), LIM)
    # |a| is clipped to a_max (aimed 1e-4 inside the limit)
    assert v1[:, 0].tolist() == pytest.approx([3.0, 0.0, 0.0], abs=1e-3)


def test_vertical_command_from_rest_cannot_climb_straight_up():
    """ψ_max = 45° means |v_z| <= |v_h|: from a hover, a pure climb command yields a hover."""
    p = torch.tensor([[0.0], [0.0], [150.0]])
    _, v1 = advance(p, torch.zeros(3, 1), torch.tensor([[0.0], [0.0], [3.0]]), LIM)
    assert v1.abs().max().item() == pytest.approx(0.0, abs=1e-6)


def test_full_reversal_turns_at_most_theta_max():
    p = torch.tensor([[0.0], [0.0], [150.0]])
    v = torch.tensor([[10.0], [0.0], [0.0]])
    _, v1 = advance(p, v, torch.tensor([[-100.0], [1.0], [0.0]]), LIM)
    ang = math.degrees(math.atan2(v1[1, 0].item(), v1[0, 0].item()))
    assert abs(ang) <= 60.0 + 1e-3
    assert (v1 - v).norm().item() <= 3.0 + 1e-5


def test_braking_invariant_near_ceiling():
    """Climbing at 7 m/s, 8 m below h_max: it must start braking now (7²/6 = 8.2 m > 8 m)."""
    p = torch.tensor([[0.0], [0.0], [292.0]])
    v = torch.tensor([[7.0], [0.0], [7.0]])
    p1, v1 = advance(p, v, torch.tensor([[0.0], [0.0], [3.0]]), LIM)
    vz = v1[2, 0].item()
    assert p1[2, 0].item() + vz * vz / 6.0 <= 300.0 + 1e-4
    assert vz < 7.0


def test_safe_fallback_is_feasible_from_any_invariant_state():
    """The λ = 0 fallback of `project` (keep v_h, brake v_z) is feasible — checked on 100k states."""
    g = torch.Generator().manual_seed(0)
    n = 100_000
    vh = torch.randn(2, n, generator=g) * 5
    vz = (torch.rand(n, generator=g) * 2 - 1) * vh.norm(dim=0)  # inside the climb cone
    v = torch.cat([vh, vz[None]], 0)
    v = v * torch.clamp(10.0 / v.norm(dim=0), max=1.0)
    vz = v[2]
    brake = vz * vz / 6.0
    z = 100.0 + brake * (vz < 0) + torch.rand(n, generator=g) * (200.0 - brake)  # invariant holds
    v_safe = torch.cat([v[:2], (vz.sign() * (vz.abs() - 3.0).clamp_min(0))[None]], 0)
    ok = feasible(z, v, v_safe, LIM, 10.0, 3.0)
    assert ok.all()


COMMANDS = st.sampled_from(["bang", "reverse", "climb", "dive", "random", "zero", "spiral"])


def _command(kind: str, t: int, g: torch.Generator, shape) -> torch.Tensor:
    if kind == "bang":
        return torch.randint(0, 2, shape, generator=g).float() * 2 - 1
    if kind == "reverse":
        return torch.ones(shape) * (1 if t % 2 else -1)
    if kind == "climb":
        return torch.tensor([0.0, 0.0, 1.0]).expand(shape)
    if kind == "dive":
        return torch.tensor([0.0, 0.0, -1.0]).expand(shape)
    if kind == "spiral":
        a = t * 2.0
        return torch.tensor([math.cos(a), math.sin(a), 1.0]).expand(shape)
    if kind == "zero":
        return torch.zeros(shape)
    return torch.rand(shape, generator=g) * 2 - 1


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(plan=st.lists(st.tuples(COMMANDS, st.integers(1, 12)), min_size=3, max_size=8),
       seed=st.integers(0, 2**16), low=st.booleans())
def test_hostile_command_sequences_respect_every_limit(plan, seed, low):
    """Bang-bang, full reversals, hard climbs and dives next to both altitude limits."""
    # a task region that touches h_min (low) or h_max (high) so both limits are exercised
    over = dict(arena_center=(0.0, 0.0, 150.0), h_max=210.0) if not low else {}
    env = make_env("planning", num_envs=8, n_agents=4, max_agents=5, seed=seed, **over)
    cfg = env.cfg
    g = torch.Generator().manual_seed(seed)
    td = env.reset()
    t = 0
    for kind, reps in plan:
        for _ in range(reps):
            p0, v0 = td["agents", "position"].clone(), td["agents", "velocity"].clone()
            td = env.step(actions_for(env, _command(kind, t, g, (8, 5, 3))))
            nxt = td["next"]
            check_limits(cfg, p0, v0, nxt["agents", "position"], nxt["agents", "velocity"], nxt["agents", "mask"])
            td = nxt
            t += 1
            if t >= cfg.max_steps - 1:
                return


def test_thousands_of_random_hostile_steps_large_batch():
    """512 envs x 10 UAVs x 120 steps of mixed hostile commands (614k UAV-steps), near both limits."""
    env = make_env("deception", num_envs=512, n_agents=10, max_agents=10, seed=3, max_steps=200,
                   h_max=205.0, n_obstacles=6)
    cfg = env.cfg
    g = torch.Generator().manual_seed(1)
    td = env.reset()
    kinds = ["bang", "reverse", "climb", "dive", "random", "spiral"]
    reach = dict(z_lo=1e9, z_hi=0.0, turn=0.0, speed=0.0, acc=0.0)
    for t in range(120):
        shape = (512, 10, 3)
        mix = torch.stack([_command(k, t, g, shape) for k in kinds])  # [K, B, n, 3]
        pick = torch.randint(0, len(kinds), (512, 10), generator=g)
        cmd = torch.gather(mix, 0, pick.view(1, 512, 10, 1).expand(1, 512, 10, 3))[0]
        p0, v0 = td["agents", "position"].clone(), td["agents", "velocity"].clone()
        td = env.step(actions_for(env, cmd))["next"]
        p1, v1 = td["agents", "position"], td["agents", "velocity"]
        check_limits(cfg, p0, v0, p1, v1, td["agents", "mask"])
        h0, h1 = v0[..., :2], v1[..., :2]
        both = (h0.norm(dim=-1) > 0.1) & (h1.norm(dim=-1) > 0.1)
        cos = (h0 * h1).sum(-1) / (h0.norm(dim=-1) * h1.norm(dim=-1)).clamp_min(1e-9)
        turns = torch.arccos(cos.clamp(-1, 1))[both]
        if turns.numel():
            reach["turn"] = max(reach["turn"], math.degrees(turns.max().item()))
        reach["z_lo"] = min(reach["z_lo"], p1[..., 2].min().item())
        reach["z_hi"] = max(reach["z_hi"], p1[..., 2].max().item())
        reach["speed"] = max(reach["speed"], v1.norm(dim=-1).max().item())
        reach["acc"] = max(reach["acc"], (v1 - v0).norm(dim=-1).max().item())
    # the commands drove the UAVs to every limit, so the property above was tested where it matters
    assert reach["z_lo"] < cfg.h_min + 0.5 and reach["z_hi"] > cfg.h_max - 0.5, reach
    assert reach["turn"] > 59.0 and reach["speed"] > 9.9 and reach["acc"] > 2.99, reach
