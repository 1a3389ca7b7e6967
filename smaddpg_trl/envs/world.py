"""The batched 3D world: bodies, scripted movers, contact forces, geometry and shared reward terms.

Scenarios only place bodies, read geometry and combine reward terms; `World.search` (`envs.search`) finds neighbours.
Layout: component-first, env batch *last* (positions ``[3, E, B]``, float masks ``[E, B]``, pair tables
``[U, E, B]``) so every op loops over the envs contiguously; blends are `torch.lerp` (`torch.where` is slow on CPU).
Bodies along E = U + O + L: UAVs (the mobile groups, in order), air obstacles (spheres, scripted waypoint followers),
landmarks (cubes; scripted when ``moving_targets``). Inactive slots never move, take no force and are invisible."""

from __future__ import annotations

import math

import torch

from . import search, selected, streamed, tables
from .config import WorldConfig
from .kinematics import Limits, norm, project
from .tables import BIG

_M32 = 0xFFFFFFFF
CHUNK = 1 << 20  # pair entries of a chunk of UAV rows of the streamed search's small tables (`World.row_chunks`)


def hash_uniform(seed: torch.Tensor, step: torch.Tensor, n: int) -> torch.Tensor:
    """Uniform [0, 1) samples [3, n, B] from per-env seeds and step counters [B] (obstacle waypoints): a murmur-style
    integer hash (products below 2^63) fuses into a compiled step, where a `torch.Generator` cannot."""
    idx = torch.arange(3 * n, device=seed.device).view(3, n, 1)
    x = ((seed * 0x27D4EB2D) & _M32) + ((step * 0x165667B1) & _M32) + ((idx * 0x61C88647) & _M32)
    x = x & _M32
    x = x ^ (x >> 16)
    x = (x * 0x7FEB352D) & _M32
    x = x ^ (x >> 15)
    x = (x * 0x5BD1E995) & _M32
    x = x ^ (x >> 16)
    return (x >> 8).float() * (1.0 / (1 << 24))


class World:
    """The bodies of B envs, their physics and geometry."""

    def __init__(self, cfg: WorldConfig, batch: int, n_uav: int, n_obstacles: int, n_landmarks: int,
                 device: torch.device, generator: torch.Generator, compiled: bool = False):
        """``compiled``: the env's step runs under `torch.compile` (the neighbour search resolves for it)."""
        self.cfg, self.B, self.device, self.gen = cfg, batch, device, generator
        self.U, self.O, self.L = n_uav, n_obstacles, n_landmarks
        self.E = E = n_uav + n_obstacles + n_landmarks
        self.uav, self.obstacles = slice(0, n_uav), slice(n_uav, n_uav + n_obstacles)
        self.landmarks = slice(n_uav + n_obstacles, E)
        f32 = dict(dtype=torch.float32, device=device)
        self.center = torch.tensor(cfg.arena_center, **f32).view(3, 1, 1)
        self.half = torch.tensor(cfg.arena_half_extent, **f32).view(3, 1, 1)
        kind = torch.tensor([0] * n_uav + [1] * n_obstacles + [2] * n_landmarks, device=device)
        self.v_max = v_max = torch.tensor([cfg.v_max, cfg.obstacle_speed, cfg.target_speed], **f32)[kind].view(E, 1)
        a_max = torch.tensor([cfg.a_max, cfg.obstacle_accel, cfg.obstacle_accel], **f32)[kind].view(E, 1)
        self.scripted = ((kind == 1) | ((kind == 2) & cfg.moving_targets)).float().view(E, 1)
        # bodies [0, movers) move; the step leaves static landmarks out (with v = 0 they stay exactly in place)
        self.movers = M = E if cfg.moving_targets else n_uav + n_obstacles
        self._move_limits = Limits(dt=cfg.dt, v_max=v_max[:M], a_max=a_max[:M], h_min=cfg.h_min, h_max=cfg.h_max,
                                   cos_theta=math.cos(cfg.theta_max), tan_psi=math.tan(cfg.psi_max),
                                   heading_eps=cfg.heading_eps)
        # contact distance of each (UAV, body) pair; landmarks never collide (-BIG -> huge gap)
        radius = torch.tensor([cfg.r_uav, cfg.r_adv, -BIG], **f32)[kind]
        self.contact_d = (cfg.r_uav + radius).expand(n_uav, E).unsqueeze(-1)  # [U, E, 1]
        self.not_self = (1.0 - torch.eye(n_uav, E, **f32)).unsqueeze(-1)  # [U, E, 1]: 0 on a UAV's own pair
        n = max(E, tables.RANK_PAD)
        self._tie = torch.ones(n, n, **f32).triu(1).unsqueeze(-1)  # [i, j] = 1 if i < j
        self._ranks = torch.arange(n, **f32)
        self.p, self.v, self.wp = (torch.zeros(3, E, batch, **f32) for _ in range(3))  # p, v, waypoints
        self.act = torch.zeros(E, batch, **f32)
        self.steps, self.noise_seed = (torch.zeros(batch, dtype=torch.long, device=device) for _ in range(2))
        self.search = search.resolve(cfg.neighbour_search, n_uav, E, batch, compiled)
        self.rel = self.dist = self.gap = self.hidden = None
        self._sel: dict = {}
        self.geometry()

    def warm(self) -> None:
        """Compile the ``streamed`` search's kernels on this world's shapes, so that no step compiles."""
        if self.search.name == "streamed":
            selected.warm(self)

    def sample_points(self, *shape: int) -> torch.Tensor:
        """Uniform points in the spawn box (task region shrunk by spawn_margin): [B, *shape, 3]."""
        u = torch.rand(self.B, *shape, 3, device=self.device, generator=self.gen)
        return self.center.view(3) + (2.0 * u - 1.0) * (self.half.view(3) - self.cfg.spawn_margin)

    def sample_separated(self, n: int, min_dist: float, tries: int = 8) -> torch.Tensor:
        """n points per env [B, n, 3], re-drawing (vectorised, `tries` rounds) those too close."""
        pts = self.sample_points(n)
        eye = torch.eye(n, device=self.device, dtype=torch.bool)
        for _ in range(tries):
            d = torch.cdist(pts, pts).masked_fill(eye, BIG)
            clash = (d < min_dist).triu(1).any(-2)  # redraw the later point of each clashing pair
            pts = torch.where(clash.unsqueeze(-1), self.sample_points(n), pts)
        return pts

    def reset(self, mask: torch.Tensor, pos: torch.Tensor, active: torch.Tensor) -> None:
        """Reset the envs in `mask` [B] to bodies at `pos` [B,E,3] with `active` [B,E], at rest."""
        m = mask.float()
        self.p = torch.lerp(self.p, pos.permute(2, 1, 0).to(self.p), m)
        self.v = self.v * (1.0 - m)
        self.wp = torch.lerp(self.wp, self.sample_points(self.E).permute(2, 1, 0), m)
        self.act = torch.lerp(self.act, active.T.float(), m)
        self.steps = torch.where(mask, 0, self.steps)
        seed = torch.randint(0, 2**31 - 1, (self.B,), device=self.device, generator=self.gen)
        self.noise_seed = torch.where(mask, seed, self.noise_seed)
        self.geometry()

    def step(self, uav_vel_cmd: torch.Tensor) -> None:
        """Advance one dt. uav_vel_cmd: desired UAV velocities [3, U, B] (m/s)."""
        cfg, U, M = self.cfg, self.U, self.movers
        # (the hash of every non-UAV body: a body's noise depends on its index among them)
        noise = hash_uniform(self.noise_seed, self.steps, self.E - U)[:, : M - U]
        # scripted movers fly to a waypoint at their own speed limit, and pick a new one on arrival
        p, wp, scripted = self.p[:, U:M], self.wp[:, U:M], self.scripted[U:M]
        reached = (norm(wp - p) < 10.0).float() * scripted
        wp = torch.lerp(wp, self.center + (2.0 * noise - 1.0) * (self.half - cfg.spawn_margin), reached)
        self.wp = torch.cat([self.wp[:, :U], wp, self.wp[:, M:]], dim=1)
        to_wp = wp - p
        wp_cmd = to_wp * (self.v_max[U:M] / norm(to_wp).clamp_min(1e-6)) * scripted
        acc = (torch.cat([uav_vel_cmd, wp_cmd], dim=1) - self.v[:, :M]) / cfg.dt
        # contact forces on UAVs from UAVs and obstacles: a = f / m enters before the projection
        force = torch.cat([self.contact_force(), torch.zeros_like(acc[:, U:])], dim=1)
        act = self.act[:M]
        acc = (acc + force / cfg.mass) * act
        v = project(self.p[2, :M], self.v[:, :M], acc, self._move_limits) * act
        self.v = torch.cat([v, self.v[:, M:]], dim=1)
        self.p = torch.cat([self.p[:, :M] + v * cfg.dt, self.p[:, M:]], dim=1)  # eq. 12 exactly; inactive bodies add 0
        self.steps = self.steps + 1
        self.geometry(visibility=False)  # bodies moved; none appeared or left

    def contact_force(self) -> torch.Tensor:
        """MPE-style soft contact, k · margin · softplus(−gap / margin) along the separation: [3, U, B]."""
        if self.cfg.contact_force == 0:
            return torch.zeros_like(self.p[:, : self.U])
        return tables.contact_force(self) if self.search.tables else selected.contact_force(self)

    def row_chunks(self, m: int) -> list[slice]:
        """UAV rows of pair tables [U, m, B]: one chunk with ``tables``, else chunks of <= `CHUNK` entries."""
        if self.search.tables or self.U * m * self.B <= CHUNK:
            return [slice(0, self.U)]
        per = max(1, CHUNK // max(m * self.B, 1))
        return [slice(i, min(i + per, self.U)) for i in range(0, self.U, per)]

    def drop_pair_tables(self) -> None:
        """Forget this step's pair tables and neighbour features (the compiled step's last call: each tensor left on an
        object is one more buffer its kernel writes; the next contact force rebuilds the same entries)."""
        if self.search.tables:
            self.rel = self.dist = self.gap = None
        self.neighbour_parts = None

    def geometry(self, visibility: bool = True) -> None:
        """Contact flags, gaps and neighbour features by `search`; ``visibility``: `act` changed, remask the pairs."""
        if self.search.tables:
            tables.geometry(self, visibility)
        else:
            selected.geometry(self)

    def contact_flags(self, min_gap: torch.Tensor, uav_gap: torch.Tensor, obstacle_gap: torch.Tensor | None) -> None:
        """Contacts (all, with UAVs, with obstacles), critical zones, range and each UAV's closest surface gap (m), from
        its closest gap [U, B] to any body, UAV and obstacle (None: none)."""
        act_u = self.act[: self.U]
        self.real_collision = (min_gap <= 0).float() * act_u  # [U, B]
        self.collision_uav = (uav_gap <= 0).float() * act_u
        self.collision_obstacle = ((obstacle_gap <= 0).float() * act_u if obstacle_gap is not None
                                   else torch.zeros_like(act_u))
        self.min_gap = min_gap + (1.0 - act_u) * BIG
        self.pseudo_collision = (min_gap <= 2 * self.cfg.r_critic).float() * act_u - self.real_collision
        self.out_of_range = (((self.p[:, : self.U] - self.center).abs() - self.half).amax(0) > 0).float() * act_u

    nearest = tables.nearest  # the features of each UAV's k nearest bodies of a block

    def nearest_landmark(self) -> torch.Tensor:
        """Index of the nearest visible landmark of every UAV [U, B], the first on ties (amin + masked index min: faster
        than ``argmin`` over a middle dim); without tables the first of its selection."""
        if self.dist is None:
            if "landmarks" in self._sel:
                return self._sel["landmarks"][0][:, 0]
            d = self._sel["landmark_table"][0]
        else:
            d = self.dist[:, self.landmarks]  # [U, L, B]
        L = d.shape[1]
        idx = torch.arange(L, device=d.device, dtype=d.dtype).view(1, L, 1)
        return torch.where(d == d.amin(1, keepdim=True), idx, float(L)).amin(1).long()

    def rel_to(self, rows, cols) -> torch.Tensor:
        """Vectors (other − self) [3, n, m, B] from UAVs ``rows`` to bodies ``cols`` (slices; an index drops a dim)."""
        if self.rel is not None:
            return self.rel[:, rows, cols]
        q, c = self.p[:, rows], self.p[:, cols]  # (the entries `rel` would hold, bit for bit)
        return (c.unsqueeze(1) if isinstance(rows, slice) else c) - (q.unsqueeze(-2) if isinstance(cols, slice) else q)

    def closest_uav(self, rows: slice, block: slice) -> torch.Tensor:
        """Distance [m, B] from each body of ``block`` to the closest visible UAV of ``rows`` (>= BIG if none)."""
        if self.dist is not None:
            return self.dist[rows, block].amin(0)
        return streamed.closest(self.p[:, rows], self.act[rows], self.p[:, block], self.act[block],
                                self.search.compile_kernels)  # (the same float distances)

    def vec_to(self, rows: slice, block: slice, idx: torch.Tensor) -> torch.Tensor:
        """Vector from each UAV in `rows` to body ``block[idx]``: idx [n, B] -> [3, n, B]."""
        # the chosen bodies' positions first, then the subtraction `rel_to` would make: its entries, bit for bit
        return self.pick(self.p[:, block], idx) - self.p[:, rows]

    def pick(self, x: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
        """``x[..., idx[i, b], b]`` for x [..., m, B], idx [n, B]: [..., n, B] (`tables.pick`)."""
        return tables.pick(x, idx, self.search.fused and x.shape[-2] <= tables.RANK_PAD)

    def safety_reward(self, rows: slice) -> torch.Tensor:
        """r_s + r_c + r_o (eqs. 16, 17, 19) for the UAVs in `rows`: [n, B]."""
        cfg = self.cfg
        return (cfg.r_step + cfg.r_col * self.real_collision[rows]
                + cfg.r_pseudo * self.pseudo_collision[rows] + cfg.r_out * self.out_of_range[rows])

    def flight_reward(self, rows: slice, goal_dist: torch.Tensor) -> torch.Tensor:
        """Eq. 20, r = r_g + r_s + r_c + r_a + r_o, r_g = −d / distance_scale; goal_dist [U, B] for every UAV."""
        cfg = self.cfg
        d = goal_dist[rows]
        r_a = cfg.r_arr * (d <= cfg.d_aim).float()
        if cfg.arrival_needs_clearance:
            r_a = r_a * (1.0 - self.real_collision[rows])
        return -d / cfg.distance_scale + r_a + self.safety_reward(rows)
