"""The UAV flight model (paper eqs. 11–15) as a feasibility projection.

Every mover in the world (UAVs, air obstacles, moving targets) is advanced by `advance`:

    v_t = project(v_{t-1}, a_cmd),   p_t = p_{t-1} + v_t · dt          (eqs. 11–12, exactly)

`project` returns a velocity that satisfies all five limits of eq. 15 *simultaneously*:

* |a| <= a_max with a = (v_t − v_{t-1}) / dt,
* |v_t| <= v_max,
* the turning angle between the horizontal parts of v_{t-1} and v_t (= between consecutive
  horizontal displacements, eq. 13) <= θ_max, whenever both have a heading,
* |climb / descent angle| <= ψ_max (eq. 14), i.e. |v_z| <= tan ψ_max · |v_h|,
* h_min <= z_t <= h_max — and, so that the next step is always feasible too, the *braking
  invariant*  z_t + v_z²/(2 a_max) <= h_max  (climbing) and  z_t − v_z²/(2 a_max) >= h_min
  (descending). u²/(2a) bounds the discrete braking distance Σ_k (u − k a dt)⁺ dt from above.

Why a hand-written projection: no library enforces this combination of a non-convex climb cone,
a heading cone and a braking-distance altitude band. The construction:

1. clip the command to a_max, integrate, clip speed, project into the heading cone, then into the
   climb cone, then into the altitude interval, then back into the acceleration ball;
2. *safe fallback*: keep the horizontal velocity, brake the vertical one by a_max·dt. Given the
   invariant at t−1 this velocity satisfies every limit (proof in `tests/envs/test_kinematics.py`);
3. try the candidates v_safe + λ (v_1 − v_safe), λ ∈ {1, ¾, ½, ¼, 0}, and keep the largest λ that
   passes an exact check of all limits. λ = 0 always passes, so feasibility holds by construction,
   with no Python branch and no host sync.

All functions are pure tensor code over arbitrary leading dimensions.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

_LAMBDAS = (1.0, 0.75, 0.5, 0.25, 0.0)
# The constructive steps aim slightly inside the limits so that float32 rounding never pushes a
# candidate out of the exact check in step 3.
_SHRINK = 1.0 - 1e-4


@dataclass(frozen=True)
class Limits:
    """Kinematic limits; v_max / a_max may be tensors broadcastable to the movers' leading dims."""

    dt: float
    v_max: torch.Tensor | float
    a_max: torch.Tensor | float
    h_min: float
    h_max: float
    cos_theta: float
    tan_psi: float
    heading_eps: float


def _norm(x: torch.Tensor) -> torch.Tensor:
    return torch.linalg.vector_norm(x, dim=-1, keepdim=True)


def _clip_norm(x: torch.Tensor, max_norm) -> torch.Tensor:
    n = _norm(x)
    return x * torch.clamp(max_norm / n.clamp_min(1e-12), max=1.0)


def vz_interval(z: torch.Tensor, lim: Limits, a_max: torch.Tensor, slack: float = 0.0):
    """Vertical speeds that keep the braking invariant after the step: [lo, hi] (each [..., 1])."""
    dt = lim.dt
    room_up = (lim.h_max - slack - z).clamp_min(0.0)
    room_dn = (z - lim.h_min - slack).clamp_min(0.0)
    hi = a_max * (torch.sqrt(dt * dt + 2.0 * room_up / a_max) - dt)
    lo = -a_max * (torch.sqrt(dt * dt + 2.0 * room_dn / a_max) - dt)
    return lo, hi


def feasible(z: torch.Tensor, v: torch.Tensor, w: torch.Tensor, lim: Limits, v_max, a_max):
    """Exact check of all limits for K candidate velocities per mover.

    z: [..., 1] altitude before the step; v: [..., 3] previous velocity; w: [..., K, 3];
    v_max / a_max: scalars or [..., 1]. Returns bool [..., K].
    """
    dt = lim.dt
    v = v.unsqueeze(-2)
    acc_ok = _norm(w - v).squeeze(-1) <= a_max * dt
    spd_ok = _norm(w).squeeze(-1) <= v_max
    vh, wh = v[..., :2], w[..., :2]
    nvh, nwh = _norm(vh).squeeze(-1), _norm(wh).squeeze(-1)
    dot = (vh * wh).sum(-1)
    has_heading = (nvh > lim.heading_eps) & (nwh > lim.heading_eps)
    turn_ok = ~has_heading | (dot >= lim.cos_theta * nvh * nwh)
    wz = w[..., 2]
    climb_ok = wz.abs() <= lim.tan_psi * nwh
    z_new = z + wz * dt
    brake = wz * wz / (2.0 * a_max)
    alt_ok = (z_new + torch.where(wz > 0, brake, 0.0) <= lim.h_max) & (
        z_new - torch.where(wz < 0, brake, 0.0) >= lim.h_min
    )
    return acc_ok & spd_ok & turn_ok & climb_ok & alt_ok


def project(z: torch.Tensor, v: torch.Tensor, a_cmd: torch.Tensor, lim: Limits) -> torch.Tensor:
    """Feasible next velocity closest (heuristically) to v + a_cmd·dt.

    z: [..., 1] altitude; v, a_cmd: [..., 3]. v_max / a_max of `lim` broadcast to [..., 1].
    Requires the invariant at the input (true at reset: v = 0 inside [h_min, h_max]).
    """
    dt = lim.dt
    v_max = torch.as_tensor(lim.v_max, dtype=v.dtype, device=v.device)
    a_max = torch.as_tensor(lim.a_max, dtype=v.dtype, device=v.device)
    vm_in, am_in = v_max * _SHRINK, a_max * _SHRINK

    # 1. command -> acceleration ball -> speed ball
    w = v + _clip_norm(a_cmd, am_in) * dt
    w = _clip_norm(w, vm_in)
    wh, wz = w[..., :2], w[..., 2:]

    # 2. heading cone around the previous horizontal direction (convex for θ_max <= 90°)
    vh = v[..., :2]
    nvh = _norm(vh)
    u = vh / nvh.clamp_min(1e-12)
    along = (wh * u).sum(-1, keepdim=True)
    perp = wh - along * u
    nperp = _norm(perp)
    nwh = _norm(wh)
    cos_t = lim.cos_theta * (1.0 + 1e-5)  # aim a hair inside the cone
    sin_t = (1.0 - cos_t * cos_t) ** 0.5
    outside = (nvh > lim.heading_eps) & (along < cos_t * nwh)
    boundary = cos_t * u + sin_t * perp / nperp.clamp_min(1e-12)
    wh = torch.where(outside, (wh * boundary).sum(-1, keepdim=True).clamp_min(0.0) * boundary, wh)

    # 3. climb cone |w_z| <= tan ψ |w_h|: project (|w_h|, |w_z|) onto the line z = tan ψ · h
    t = lim.tan_psi * _SHRINK
    nwh = _norm(wh)
    steep = wz.abs() > t * nwh
    c = ((nwh + t * wz.abs()) / (1.0 + t * t))
    # direction of the horizontal part: its own, else the previous heading, else none (-> hover)
    dir_h = torch.where(nwh > 1e-9, wh / nwh.clamp_min(1e-12), torch.where(nvh > 1e-9, u, 0.0))
    has_dir = (nwh > 1e-9) | (nvh > 1e-9)
    c = torch.where(has_dir, c, 0.0)
    wh = torch.where(steep, c * dir_h, wh)
    wz = torch.where(steep, torch.sign(wz) * t * c, wz)

    # 4. altitude band with braking invariant
    lo, hi = vz_interval(z, lim, a_max, slack=1e-3)
    wz = torch.minimum(torch.maximum(wz, lo), hi)
    w = torch.cat([wh, wz], dim=-1)

    # 5. back into the acceleration ball
    w = v + _clip_norm(w - v, am_in * dt)

    # 6. safe fallback and the λ ladder
    vz = v[..., 2:]
    vz_safe = torch.sign(vz) * (vz.abs() - a_max * dt).clamp_min(0.0)
    v_safe = torch.cat([vh, vz_safe], dim=-1)
    lam = torch.tensor(_LAMBDAS, dtype=v.dtype, device=v.device).view(-1, 1)
    cands = v_safe.unsqueeze(-2) + lam * (w - v_safe).unsqueeze(-2)  # [..., K, 3]
    ok = feasible(z, v, cands, lim, v_max, a_max)
    ok[..., -1] = True  # λ = 0 is feasible by construction (see module docstring)
    first = torch.argmax(ok.to(torch.uint8), dim=-1, keepdim=True)  # first True = largest λ
    return torch.gather(cands, -2, first.unsqueeze(-1).expand(*first.shape, 3)).squeeze(-2)


def advance(p: torch.Tensor, v: torch.Tensor, a_cmd: torch.Tensor, lim: Limits):
    """One step of eqs. 11–12 under eq. 15: returns (p_t, v_t) with p_t = p_{t-1} + v_t·dt exactly."""
    v_new = project(p[..., 2:], v, a_cmd, lim)
    return p + v_new * lim.dt, v_new
