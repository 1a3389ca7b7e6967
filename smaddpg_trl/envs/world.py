"""The batched 3D world: bodies, scripted movers, contact forces, geometry and shared reward terms.

Physics lives here once; scenarios (``smaddpg_trl/envs/scenarios``) only place bodies, read
geometry and combine reward terms. Every tensor has the env batch as its first dim ``[B, ...]``.

Body layout along the entity dim E = U + O + L:
  ``[0, U)`` UAVs (all mobile groups of the scenario, in group order),
  ``[U, U+O)`` air obstacles (spheres, scripted waypoint followers),
  ``[U+O, E)`` landmarks / targets (cubes; scripted like obstacles when ``moving_targets``).
Inactive slots have zero velocity, take no force, are invisible to geometry and never move.
"""

from __future__ import annotations

import math

import torch

from .config import WorldConfig
from .kinematics import Limits, advance

INF = float("inf")


class World:
    def __init__(self, cfg: WorldConfig, batch: int, n_uav: int, n_obstacles: int, n_landmarks: int,
                 device: torch.device, generator: torch.Generator):
        self.cfg, self.B, self.device, self.gen = cfg, batch, device, generator
        self.U, self.O, self.L = n_uav, n_obstacles, n_landmarks
        self.E = n_uav + n_obstacles + n_landmarks
        f32 = dict(dtype=torch.float32, device=device)
        self.center = torch.tensor(cfg.arena_center, **f32)
        self.half = torch.tensor(cfg.arena_half_extent, **f32)
        kinds = [0] * n_uav + [1] * n_obstacles + [2] * n_landmarks
        kind = torch.tensor(kinds, device=device)
        self.v_max = torch.tensor([cfg.v_max, cfg.obstacle_speed, cfg.target_speed], **f32)[kind].unsqueeze(-1)
        self.a_max = torch.tensor([cfg.a_max, cfg.obstacle_accel, cfg.obstacle_accel], **f32)[kind].unsqueeze(-1)
        self.scripted = (kind == 1) | ((kind == 2) & cfg.moving_targets)
        self.limits = Limits(
            dt=cfg.dt, v_max=self.v_max, a_max=self.a_max, h_min=cfg.h_min, h_max=cfg.h_max,
            cos_theta=math.cos(cfg.theta_max), tan_psi=math.tan(cfg.psi_max), heading_eps=cfg.heading_eps,
        )
        self.pos = torch.zeros(batch, self.E, 3, **f32)
        self.vel = torch.zeros(batch, self.E, 3, **f32)
        self.waypoint = torch.zeros(batch, self.E, 3, **f32)
        self.active = torch.zeros(batch, self.E, dtype=torch.bool, device=device)
        self.steps = torch.zeros(batch, dtype=torch.long, device=device)
        self.geometry()

    # ------------------------------------------------------------------ slices
    @property
    def uav(self) -> slice:
        return slice(0, self.U)

    @property
    def obstacles(self) -> slice:
        return slice(self.U, self.U + self.O)

    @property
    def landmarks(self) -> slice:
        return slice(self.U + self.O, self.E)

    # ------------------------------------------------------------------ sampling
    def sample_points(self, *shape: int) -> torch.Tensor:
        """Uniform points in the spawn box (task region shrunk by spawn_margin): [B, *shape, 3]."""
        u = torch.rand(self.B, *shape, 3, device=self.device, generator=self.gen)
        span = self.half - self.cfg.spawn_margin
        return self.center + (2.0 * u - 1.0) * span

    def sample_separated(self, n: int, min_dist: float, tries: int = 8) -> torch.Tensor:
        """n points per env, re-drawing (vectorised, `tries` rounds) those closer than min_dist."""
        pts = self.sample_points(n)
        for _ in range(tries):
            d = torch.cdist(pts, pts) + torch.eye(n, device=self.device) * INF
            clash = (d < min_dist).triu(1).any(-2)  # redraw the later point of each clashing pair
            pts = torch.where(clash.unsqueeze(-1), self.sample_points(n), pts)
        return pts

    def reset(self, mask: torch.Tensor, pos: torch.Tensor, active: torch.Tensor) -> None:
        """Reset the envs in `mask` [B] to bodies at `pos` [B,E,3] with `active` [B,E], at rest."""
        m = mask.view(-1, 1, 1)
        self.pos = torch.where(m, pos, self.pos)
        self.vel = torch.where(m, 0.0, self.vel)
        self.waypoint = torch.where(m, self.sample_points(self.E), self.waypoint)
        self.active = torch.where(mask.view(-1, 1), active, self.active)
        self.steps = torch.where(mask, 0, self.steps)
        self.geometry()

    # ------------------------------------------------------------------ physics
    def step(self, uav_vel_cmd: torch.Tensor) -> None:
        """Advance one dt. uav_vel_cmd: desired UAV velocities [B,U,3] (m/s, any norm)."""
        cfg = self.cfg
        # scripted movers fly to a waypoint at their own speed limit; a new one once reached
        to_wp = self.waypoint - self.pos
        reached = (to_wp.norm(dim=-1, keepdim=True) < 10.0) & self.scripted.view(1, -1, 1)
        self.waypoint = torch.where(reached, self.sample_points(self.E), self.waypoint)
        to_wp = self.waypoint - self.pos
        wp_cmd = to_wp * (self.v_max / to_wp.norm(dim=-1, keepdim=True).clamp_min(1e-6))
        wp_cmd = torch.where(self.scripted.view(1, -1, 1), wp_cmd, 0.0)
        vel_cmd = torch.cat([uav_vel_cmd, wp_cmd[:, self.U:]], dim=1)
        acc = (vel_cmd - self.vel) / cfg.dt
        # contact forces on UAVs from UAVs and obstacles (a = f / m enters before the projection)
        acc[:, : self.U] += self.contact_force() / cfg.mass
        act = self.active.unsqueeze(-1)
        acc = torch.where(act, acc, 0.0)
        pos, vel = advance(self.pos, self.vel, acc, self.limits)
        self.pos = torch.where(act, pos, self.pos)
        self.vel = torch.where(act, vel, 0.0)
        self.steps = self.steps + 1
        self.geometry()

    def contact_force(self) -> torch.Tensor:
        """MPE-style soft contact: k · margin · softplus(−gap / margin) along the separation [B,U,3]."""
        cfg = self.cfg
        if cfg.contact_force == 0:
            return torch.zeros_like(self.pos[:, : self.U])
        gap = torch.cat([self.gap_uu, self.gap_uo], dim=-1)  # [B,U,U+O]
        rel = torch.cat([self.rel_uu, self.rel_uo], dim=-2)  # others − self
        dist = torch.cat([self.d_uu, self.d_uo], dim=-1)
        mag = cfg.contact_force * cfg.contact_margin * torch.nn.functional.softplus(-gap / cfg.contact_margin)
        mag = torch.where(torch.isfinite(gap), mag, 0.0)
        push = -rel / dist.clamp_min(1e-6).unsqueeze(-1)
        return (mag.unsqueeze(-1) * push).sum(-2)

    # ------------------------------------------------------------------ geometry
    def geometry(self) -> None:
        """Pairwise vectors and distances from every UAV to every body (others − self)."""
        cfg = self.cfg
        pu = self.pos[:, : self.U]
        rel = self.pos.unsqueeze(1) - pu.unsqueeze(2)  # [B,U,E,3]
        dist = torch.linalg.vector_norm(rel, dim=-1)
        visible = self.active.unsqueeze(1) & self.active[:, : self.U].unsqueeze(2)
        eye = torch.zeros(self.U, self.E, dtype=torch.bool, device=self.device)
        eye[:, : self.U] = torch.eye(self.U, dtype=torch.bool, device=self.device)
        dist = torch.where(visible & ~eye, dist, INF)
        self.rel, self.dist = rel, dist
        u, o, l_ = self.uav, self.obstacles, self.landmarks
        self.rel_uu, self.d_uu = rel[:, :, u], dist[:, :, u]
        self.rel_uo, self.d_uo = rel[:, :, o], dist[:, :, o]
        self.rel_ul, self.d_ul = rel[:, :, l_], dist[:, :, l_]
        self.gap_uu = self.d_uu - 2 * cfg.r_uav
        self.gap_uo = self.d_uo - (cfg.r_uav + cfg.r_adv)
        min_gap = self.gap_uu.amin(-1)
        if self.O:
            min_gap = torch.minimum(min_gap, self.gap_uo.amin(-1))
        act_u = self.active[:, : self.U]
        self.real_collision = (min_gap <= 0) & act_u
        self.pseudo_collision = (min_gap <= 2 * cfg.r_critic) & ~self.real_collision & act_u
        off = ((pu - self.center).abs() > self.half).any(-1)
        self.out_of_range = off & act_u

    def nearest(self, rel: torch.Tensor, dist: torch.Tensor, vel: torch.Tensor | None, k: int) -> torch.Tensor:
        """Features of the k nearest bodies: [B, n, k·(3 [+3] + 1)] (rel pos, rel vel, present).

        rel: [B,n,m,3], dist: [B,n,m] (inf = invisible), vel: [B,n,m,3] relative velocities or None.
        """
        cfg = self.cfg
        B, n, m = dist.shape
        kk = min(k, m)
        if kk > 0:
            d, idx = torch.topk(dist, kk, dim=-1, largest=False, sorted=True)
            gi = idx.unsqueeze(-1).expand(B, n, kk, 3)
            present = torch.isfinite(d).unsqueeze(-1)
            parts = [torch.gather(rel, 2, gi) / cfg.distance_scale]
            if vel is not None:
                parts.append(torch.gather(vel, 2, gi) / cfg.v_max)
            feat = torch.cat(parts + [present.float()], dim=-1) * present
        else:
            feat = torch.zeros(B, n, 0, 3 + (3 if vel is not None else 0) + 1, device=self.device)
        if kk < k:
            feat = torch.cat([feat, feat.new_zeros(B, n, k - kk, feat.shape[-1])], dim=2)
        return feat.reshape(B, n, -1)

    # ------------------------------------------------------------------ shared reward terms
    def safety_reward(self, sl: slice) -> torch.Tensor:
        """r_s + r_c + r_o (eqs. 16, 17, 19) for the UAVs in `sl`: [B, n]."""
        cfg = self.cfg
        r_c = torch.where(self.real_collision[:, sl], cfg.r_col,
                          torch.where(self.pseudo_collision[:, sl], cfg.r_pseudo, 0.0))
        r_o = torch.where(self.out_of_range[:, sl], cfg.r_out, 0.0)
        return cfg.r_step + r_c + r_o

    def flight_reward(self, sl: slice, goal_dist: torch.Tensor) -> torch.Tensor:
        """Eq. 20, r = r_g + r_s + r_c + r_a + r_o, with r_g = −d / distance_scale to the UAV's goal."""
        cfg = self.cfg
        r_g = -goal_dist / cfg.distance_scale
        r_a = torch.where(goal_dist <= cfg.d_aim, cfg.r_arr, 0.0)
        return r_g + r_a + self.safety_reward(sl)
