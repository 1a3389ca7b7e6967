"""The UAV flight model (paper eqs. 11–15) as a feasibility projection.

Every mover (UAVs, air obstacles, moving targets) steps as v_t = project(v_{t-1}, a_cmd), p_t = p_{t-1} + v_t · dt
(eqs. 11–12 exactly). `project`'s velocity satisfies all limits of eq. 15 at once: |a| <= a_max with
a = (v_t − v_{t-1}) / dt; |v_t| <= v_max; a turn <= θ_max between the horizontal parts of v_{t-1} and v_t whenever
both have a heading (|v_h| > heading_eps, eq. 13); |v_z| <= tan ψ_max · |v_h| (eq. 14); h_min <= z_t <= h_max with
the *braking invariant* z_t ± v_z²/(2 a_max) inside [h_min, h_max], so the next step is feasible too (u²/(2a) bounds
the discrete braking distance Σ_k (u − k a dt)⁺ dt). No library enforces this mix of cones and altitude band:

1. clip to a_max, integrate, clip the speed, project into the heading and climb cones, altitude band, a_max ball;
2. *safe fallback* v_safe: keep the horizontal velocity, brake the vertical one by a_max·dt. Given the invariant
   at t−1 it meets every limit: |Δv| <= a_max dt, |v_safe| <= |v|, same heading, |v_z| shrinks, and
   z' + (u − a dt)²/2a = z + u²/2a − a dt²/2 <= h_max (or v_z' = 0, z' = z);
3. keep the largest λ ∈ {1, ½} whose v_safe + λ (v_1 − v_safe) passes an exact check of all limits, else λ = 0:
   feasible by construction, with no Python branch and no host sync.

Vectors are component-first ``[3, *batch]``, masks float and blends `torch.lerp`: on CPU, reductions over a
trailing dim of 3 and `torch.where` are far slower than plain arithmetic."""

from __future__ import annotations

from dataclasses import dataclass

import torch

_LAMBDAS = (1.0, 0.5)  # λ = 0 (the safe fallback) needs no check
_SHRINK = 1.0 - 1e-4  # the constructive steps aim inside the limits: float32 rounding never fails step 3's check


@dataclass(frozen=True)
class Limits:
    """Kinematic limits; v_max / a_max may be tensors broadcastable to the movers' batch dims."""

    dt: float
    v_max: torch.Tensor | float
    a_max: torch.Tensor | float
    h_min: float
    h_max: float
    cos_theta: float
    tan_psi: float
    heading_eps: float


def norm(x: torch.Tensor) -> torch.Tensor:
    """Norm of component-first vectors [c, ...] -> [...]."""
    return (x * x).sum(0).sqrt()


def _scale_to(n: torch.Tensor, max_norm) -> torch.Tensor:
    return torch.clamp(max_norm / n.clamp_min(1e-12), max=1.0)


def feasible(z: torch.Tensor, v: torch.Tensor, w: torch.Tensor, lim: Limits, v_max, a_max) -> torch.Tensor:
    """Exact check of all limits, bool [...], for candidate velocities w [3, ...] after z [...], v [3, ...]."""
    dt = lim.dt
    acc_ok = norm(w - v) <= a_max * dt
    spd_ok = norm(w) <= v_max
    nvh, nwh = norm(v[:2]), norm(w[:2])
    dot = (v[:2] * w[:2]).sum(0)
    has_heading = (nvh > lim.heading_eps) & (nwh > lim.heading_eps)
    turn_ok = ~has_heading | (dot >= lim.cos_theta * nvh * nwh)
    wz = w[2]
    climb_ok = wz.abs() <= lim.tan_psi * nwh
    z_new = z + wz * dt
    brake = wz * wz / (2.0 * a_max)
    alt_ok = (z_new + brake * (wz > 0) <= lim.h_max) & (z_new - brake * (wz < 0) >= lim.h_min)
    return acc_ok & spd_ok & turn_ok & climb_ok & alt_ok


def project(z: torch.Tensor, v: torch.Tensor, a_cmd: torch.Tensor, lim: Limits) -> torch.Tensor:
    """Feasible next velocity near v + a_cmd·dt (z [...], v, a_cmd [3, ...]); needs the invariant (true at reset)."""
    dt, v_max, a_max = lim.dt, lim.v_max, lim.a_max
    am_in = a_max * _SHRINK

    # 1. command -> acceleration ball -> speed ball
    w = v + a_cmd * (_scale_to(norm(a_cmd), am_in) * dt)
    w = w * _scale_to(norm(w), v_max * _SHRINK)
    wh, wz = w[:2], w[2]

    # 2. heading cone around the previous horizontal direction (convex for θ_max <= 90°)
    vh = v[:2]
    nvh = norm(vh)
    u = vh / nvh.clamp_min(1e-12)
    along = (wh * u).sum(0)
    perp = wh - along * u
    cos_t = min(lim.cos_theta * (1.0 + 1e-5), 1.0)  # aim a hair inside the cone
    sin_t = (1.0 - cos_t * cos_t) ** 0.5
    outside = ((nvh > lim.heading_eps) & (along < cos_t * norm(wh))).float()
    boundary = cos_t * u + sin_t * perp / norm(perp).clamp_min(1e-12)
    wh = torch.lerp(wh, (wh * boundary).sum(0).clamp_min(0.0) * boundary, outside)

    # 3. climb cone |w_z| <= tan ψ |w_h|: project (|w_h|, |w_z|) onto the line z = tan ψ · h
    t = lim.tan_psi * _SHRINK
    nwh = norm(wh)
    steep = (wz.abs() > t * nwh).float()
    c = (nwh + t * wz.abs()) / (1.0 + t * t)
    # no horizontal part left (a reversal projected onto the apex): w -> 0, a hover, then free to turn
    dir_h = wh / nwh.clamp_min(1e-12) * (nwh > 1e-9).float()
    wh = torch.lerp(wh, c * dir_h, steep)
    wz = torch.lerp(wz, torch.sign(wz) * t * c * norm(dir_h), steep)

    # 4. altitude band with the braking invariant
    room_up = (lim.h_max - 1e-3 - z).clamp_min(0.0)
    room_dn = (z - lim.h_min - 1e-3).clamp_min(0.0)
    hi = a_max * (torch.sqrt(dt * dt + 2.0 * room_up / a_max) - dt)
    lo = -a_max * (torch.sqrt(dt * dt + 2.0 * room_dn / a_max) - dt)
    wz = torch.minimum(torch.maximum(wz, lo), hi)
    w = torch.cat([wh, wz.unsqueeze(0)], 0)

    # 5. back into the acceleration ball
    d = w - v
    w = v + d * _scale_to(norm(d), am_in * dt)

    # 6. safe fallback and the λ ladder: keep the largest λ whose candidate passes
    vz = v[2]
    v_safe = torch.cat([vh, (torch.sign(vz) * (vz.abs() - a_max * dt).clamp_min(0.0)).unsqueeze(0)], 0)
    lam = torch.tensor(_LAMBDAS, dtype=v.dtype, device=v.device).view(-1, *([1] * z.ndim))
    step = (w - v_safe).unsqueeze(1)
    cands = v_safe.unsqueeze(1) + lam * step  # [3, K, ...]
    ok = feasible(z, v.unsqueeze(1), cands, lim, v_max, a_max)
    best = (ok.float() * lam).amax(0)  # 0 when only the fallback is feasible
    return v_safe + best * step.squeeze(1)
