"""The batched 3D world: bodies, scripted movers, contact forces, geometry and shared reward terms.

Physics lives here once; scenarios (``smaddpg_trl/envs/scenarios``) only place bodies, read
geometry and combine reward terms.

Layout: component-first, env batch *last* — positions / velocities are ``[3, E, B]``, masks are
float ``[E, B]``, pairwise tables ``[U, E, B]``. With B innermost every op (eager or fused by
`torch.compile`) runs long contiguous vectorisable loops over the envs; with B first the inner
loops would run over 3 components or a handful of neighbours. Masks are float and blends use
`torch.lerp` because `torch.where` / comparisons are 4–25x slower than arithmetic on CPU.
`pos` / `vel` give ``[B, E, 3]`` views for consumers.

Body layout along the entity dim E = U + O + L:
  ``[0, U)`` UAVs (all mobile groups of the scenario, in group order),
  ``[U, U+O)`` air obstacles (spheres, scripted waypoint followers),
  ``[U+O, E)`` landmarks / targets (cubes; scripted like obstacles when ``moving_targets``).
Inactive slots have zero velocity, take no force, are invisible to geometry and never move.
"""

from __future__ import annotations

import dataclasses
import math

import torch

from . import spatial, streamed
from .config import WorldConfig
from .kinematics import Limits, norm, project

BIG = spatial.BIG
"""Distance given to invisible pairs (finite, so that float masks never meet inf * 0); defined in `spatial`, which
world imports (not the other way)."""

_M32 = 0xFFFFFFFF

ONE_PASS, PAIR_CHUNK = 1 << 21, spatial.CHUNK
"""Pair tables ([UAV rows, m, B]) of at most `ONE_PASS` elements are built in one pass, as always (the trainer's batch,
the tests' sizes, N <= 24 at B = 1024, N <= 96 at B = 64). A larger world keeps no tables (`STREAM`: 3-4x faster at
N = 96-256); where it still builds them — with `STREAM` off — they are built in chunks of UAV
rows of at most `PAIR_CHUNK` elements, keeping no [3, U, E, B] vector table. Then the peak memory is the distance
tables', and each chunk's temporaries (<= 12 MB) stay below glibc's 32 MB mmap threshold, so they are reused instead
of page-faulted in afresh every step — what made the one-pass form slow past ~2M elements (README "World speed",
session 15). Each element gets the same float operations either way (`tests/envs/test_world_ops.py` pins the chunked
step to the one-pass one bit for bit)."""

RANK_STREAM = 1 << 22
"""A compiled step (`make_env(..., compile=True)`) streams from U³·B past this, below `ONE_PASS` too: its tables' rank
selection (`_rank_select`, what Inductor fuses) compares every pair of a UAV's bodies, U·m² a env, where the eager
step's `torch.topk` is ~U·m. Measured (deception, compiled, 2 threads, one process, alternated): B = 1024, N = 12
(2.2M) tables 4.41 / streamed 5.27 ms, N = 16 (5.0M) 8.01 / 7.50, N = 24 (16M) 15.7 / 10.5; B = 256 N = 24 (4.0M)
3.27 / 3.55; B = 64 N = 48 (7.5M) 3.50 / 3.33, N = 96 (58M) 13.3 / 4.0. The trainer's batch (B = 64, N <= 24) keeps
its tables."""

STREAM = True
"""Above `ONE_PASS` the world keeps no pair tables: its selections, contact force and closest distances come from
`streamed`'s fused kernels — eagerly and under the env's `torch.compile` alike (they are custom ops, which the compiled
step calls as one node each). False: the chunked tables (the eager form `streamed` is checked against:
``tests/envs/test_streamed.py``)."""


SMALL_BLOCK = 64
"""The spatial step (``WorldConfig.neighbour_search=blocks``) builds no all-pairs tables: the k nearest UAVs and
landmarks come from `spatial.knn` (exact: the same bodies, order and distances), blocks of at most `SMALL_BLOCK`
bodies (obstacles; a few landmarks) from their own small pair tables, and the contact force from the nearest UAVs
and every obstacle (`CONTACT_REACH`)."""

CONTACT_K = 3
"""UAVs the streamed step selects for each UAV: the ``k_agents`` (default 3) it observes, and at least this many for
its contact force. A UAV whose last selected UAV is within `CONTACT_REACH` of contact sums every UAV of its env
(`streamed.contact_rows`, compiled). Measured in deception at N = 256 (B = 64, steps 0-39 of an episode): with 3
selected, 3-11% of the (UAV, env) pairs are crowded, with 6 0-0.2%. Selecting 6 cost three passes more over every
pair, 397 against 234 ms a call at B = 1024 (sessions 26-29 selected 6 and summed the crowded rows eagerly); the
compiled rows of 3-11% cost ~50-100 ms a step there."""

PAIRS_ONCE_MAX = 16
"""The compiled tables step takes each UAV pair's contact term once (`World._contact_force_pairs_once`) up to this many
UAVs (a loop of U // 2 shifts, unrolled into the graph); a larger world sums its [U, U + O] rows."""

RANK_PAD = 8
"""`World._rank_onehot` pads its comparisons to this many bodies: inductor's `unroll_reductions_threshold` (a sum of
fewer terms is inlined into every use, not kept in a buffer)."""

CROWDED = 0.25
"""The share of crowded (UAV, env) pairs past which the streamed step computes every UAV's contact force from
`streamed.contact`'s tiles (each pair once, the tile pairs out of reach skipped) instead of each crowded UAV's row
against every UAV (`streamed.contact_rows`: F x U pairs, a pair twice when both are crowded): in a tight cluster the
tiles keep ~45% of the U² / 2 pairs (`streamed.TILE`), so past ~25% of the rows they are the cheaper (three tight
clusters per env crowd every UAV)."""

CONTACT_REACH = 20.0
"""UAVs whose contact force a UAV feels in the spatial step: its ``k_agents`` nearest (those it observes; the streamed
step: its `CONTACT_K` nearest), or every UAV when the last of them is within 20 contact margins of contact (a crowd).
A pair left out is then more than 20 margins from contact: its force k · margin · softplus(−gap / margin) is below
k · margin · 2.1e-9 (the all-pairs step sums every pair, most of them 0 or subnormal). A crowded world's tiles
(`streamed.contact`) leave out only pairs beyond this reach too."""


def hash_uniform(seed: torch.Tensor, step: torch.Tensor, n: int) -> torch.Tensor:
    """Counter-based uniform [0, 1) samples [3, n, B] from per-env seeds and step counters [B].

    Why hand-written: a `torch.Generator` cannot live inside a compiled graph, and at B=1024
    `torch.rand` alone costs ~5% of a step. This integer hash (a murmur-style finaliser, all
    products below 2^63) fuses into the step's kernel. It only picks obstacle waypoints.
    """
    idx = torch.arange(3 * n, device=seed.device).view(3, n, 1)
    x = ((seed * 0x27D4EB2D) & _M32) + ((step * 0x165667B1) & _M32) + ((idx * 0x61C88647) & _M32)
    x = x & _M32
    x = x ^ (x >> 16)
    x = (x * 0x7FEB352D) & _M32
    x = x ^ (x >> 15)
    x = (x * 0x5BD1E995) & _M32
    x = x ^ (x >> 16)
    return (x >> 8).float() * (1.0 / (1 << 24))


def _push(rel: torch.Tensor, d: torch.Tensor, gap: torch.Tensor, scale: float, margin: float,
          dim: int = 2) -> torch.Tensor:
    """The soft contact force of the pairs (rel [3, U, m, B], d, gap [U, m, B]) summed over ``dim``; ``scale`` =
    contact_force · contact_margin."""
    mag = scale * torch.nn.functional.softplus(-gap / margin)
    return -(rel * (mag / d.clamp_min(1e-6))).sum(dim)


def contact_terms(p_u: torch.Tensor, idx: torch.Tensor | None, d: torch.Tensor | None, gap: torch.Tensor | None,
                  p_o: torch.Tensor | None, d_o: torch.Tensor, gap_o: torch.Tensor, scale: float,
                  margin: float) -> tuple[torch.Tensor, torch.Tensor | None]:
    """`selected_contact`'s dense terms in one compiled kernel (`streamed._call("contact_terms", ...)`): the force
    [3, U, B] on the UAVs p_u [3, U, B] from their selected UAVs (idx, d, gap [U, k, B]; None: none, a crowded world's
    tiles hold them) plus from every obstacle (p_o [3, O, B], d_o, gap_o [U, O, B]; None: no obstacles), and the
    obstacles' part alone (None without obstacles), which a crowded UAV's row, recomputed against every UAV, adds to
    its own. Eager, these were ~12 ops over [3, U, k, B] blocks (N = 48, B = 1024: ~2.9 of the compiled step's ~21
    ms); compiled, the same float operations (`tests/envs/test_streamed.py` pins both forms bit for bit)."""
    q = p_u.unsqueeze(2)
    f_o = None if p_o is None else _push(p_o.unsqueeze(1) - q, d_o, gap_o, scale, margin)
    if idx is None:
        return f_o, f_o
    U = p_u.shape[1]
    rel = torch.gather(p_u.unsqueeze(1).expand(-1, U, -1, -1), 2, idx.unsqueeze(0).expand(3, -1, -1, -1)) - q
    force = _push(rel, d, gap, scale, margin)  # [3, U, B]
    return (force if f_o is None else force + f_o), f_o


streamed.register("contact_terms", contact_terms)


@torch.library.custom_op("smaddpg_trl::selected_contact", mutates_args=())
def selected_contact(p: torch.Tensor, act: torch.Tensor, idx: torch.Tensor, d: torch.Tensor, d_o: torch.Tensor,
                     gap_o: torch.Tensor, contact_d: torch.Tensor, scale: float, margin: float,
                     all_pairs: bool) -> torch.Tensor:
    """The contact force [3, U, B] on the U UAVs from their selected UAVs (idx, d [U, k, B], nearest first), every
    UAV for a crowded one (`CONTACT_REACH`: its last selected UAV within 20 margins of contact) and every obstacle
    (d_o, gap_o [U, O, B]); with ``all_pairs`` (the streamed step) the crowded UAVs' rows are compiled
    (`streamed.contact_rows`), and a crowded world (`CROWDED`) takes every UAV's force from `streamed.contact`'s
    tiles (every pair within `CONTACT_REACH` of contact). p [3, E, B], act [E, B] and contact_d [U, E, 1] as `World`
    keeps them.
    An op of its own: which UAVs are crowded is data (`nonzero`), so an enclosing `torch.compile` (the env's step)
    calls it as one node instead of breaking its graph there."""
    U, O = idx.shape[0], d_o.shape[1]
    gap = d - contact_d[:, :1]
    crowd_q = crowd_b = idx.new_empty(0)  # (every UAV selected: none crowded)
    tiles = None
    if d.shape[1] < U:  # some UAVs left out: those near enough to matter get every UAV
        crowded = (gap[:, -1] < CONTACT_REACH * margin) & (act[:U] > 0.5)
        crowd_q, crowd_b = crowded.nonzero(as_tuple=True)
        if all_pairs and len(crowd_q) > CROWDED * U * p.shape[2]:  # every pair of UAVs within reach, compiled
            tiles = streamed.contact(p[:, :U], act[:U], float(contact_d[0, 0, 0]), scale, margin, CONTACT_REACH)
            crowd_q = crowd_b = idx.new_empty(0)
    p_o = p[:, U : U + O] if O else None
    if tiles is None:  # the selected UAVs' and the obstacles' terms
        force, f_o = streamed._call("contact_terms", p[:, :U], idx, d, gap, p_o, d_o, gap_o, scale, margin)
    else:
        f_o = (streamed._call("contact_terms", p[:, :U], None, None, None, p_o, d_o, gap_o, scale, margin)[1]
               if O else None)
        force = tiles if f_o is None else tiles + f_o
    if all_pairs and len(crowd_q):  # the crowded UAVs against every UAV, compiled
        rows = streamed.contact_rows(p[:, :U], act[:U], crowd_q, crowd_b, float(contact_d[0, 0, 0]), scale, margin)
        force[:, crowd_q, crowd_b] = rows if f_o is None else rows + f_o[:, crowd_q, crowd_b]
    elif len(crowd_q):  # the spatial step's crowded UAVs, eagerly: [3, U, F] in pieces of ~4 MB
        per = max(1, PAIR_CHUNK // U)
        for f0 in range(0, len(crowd_q), per):
            qi, bi = crowd_q[f0 : f0 + per], crowd_b[f0 : f0 + per]
            rel_f = p[:, :U, bi] - p[:, qi, bi].unsqueeze(1)  # [3, U, F]
            others = (torch.arange(U, device=qi.device).view(U, 1) != qi).to(rel_f)
            d_f = norm(rel_f) + (1.0 - act[:U, bi] * act[qi, bi] * others) * BIG  # [U, F]
            f_f = _push(rel_f, d_f, d_f - contact_d[0, 0, 0], scale, margin, dim=1)
            force[:, qi, bi] = f_f if f_o is None else f_f + f_o[:, qi, bi]
    return force


@selected_contact.register_fake
def _(p, act, idx, d, d_o, gap_o, contact_d, scale, margin, all_pairs):
    return p.new_empty((3, idx.shape[0], p.shape[2]))


def selected_parts(w: World, sel: dict) -> list[torch.Tensor]:
    """The three `World.neighbour_parts` of a step without pair tables (`World._geometry_selected`) from its selection
    ``sel``: `World.nearest` of the UAVs, the obstacles and the landmarks."""
    cfg, lm = w.cfg, w.landmarks
    lm_feat = (w.nearest(lm, cfg.k_landmarks, False, selected=sel["landmarks"]) if "landmarks" in sel
               else w.nearest(lm, cfg.k_landmarks, False, table=sel["landmark_table"]))
    return [w.nearest(w.uav, cfg.k_agents, True, selected=sel["uav"]),
            w.nearest(w.obstacles, cfg.k_obstacles, True, table=sel["obstacles"]), lm_feat]


streamed.register("parts", selected_parts)


class World:
    def __init__(self, cfg: WorldConfig, batch: int, n_uav: int, n_obstacles: int, n_landmarks: int,
                 device: torch.device, generator: torch.Generator, use_spatial: bool | None = None):
        self.cfg, self.B, self.device, self.gen = cfg, batch, device, generator
        self.U, self.O, self.L = n_uav, n_obstacles, n_landmarks
        self.E = E = n_uav + n_obstacles + n_landmarks
        f32 = dict(dtype=torch.float32, device=device)
        self.center = torch.tensor(cfg.arena_center, **f32).view(3, 1, 1)
        self.half = torch.tensor(cfg.arena_half_extent, **f32).view(3, 1, 1)
        kind = torch.tensor([0] * n_uav + [1] * n_obstacles + [2] * n_landmarks, device=device)
        v_max = torch.tensor([cfg.v_max, cfg.obstacle_speed, cfg.target_speed], **f32)[kind].view(E, 1)
        a_max = torch.tensor([cfg.a_max, cfg.obstacle_accel, cfg.obstacle_accel], **f32)[kind].view(E, 1)
        self.v_max = v_max
        self.scripted = ((kind == 1) | ((kind == 2) & cfg.moving_targets)).float().view(E, 1)
        self.limits = Limits(
            dt=cfg.dt, v_max=v_max, a_max=a_max, h_min=cfg.h_min, h_max=cfg.h_max,
            cos_theta=math.cos(cfg.theta_max), tan_psi=math.tan(cfg.psi_max), heading_eps=cfg.heading_eps,
        )
        # bodies [0, movers) can move: UAVs, obstacles and moving targets; static landmarks keep v = 0 and their
        # place exactly (the physics of a body with no command, no force and v = 0 gives v = 0, p + 0 · dt = p), so
        # the step leaves them out (6 of deception's 17 bodies at N = 6)
        self.movers = E if cfg.moving_targets else n_uav + n_obstacles
        self._move_limits = dataclasses.replace(self.limits, v_max=v_max[: self.movers], a_max=a_max[: self.movers])
        # contact distance of each (UAV, body) pair; landmarks never collide (-BIG -> huge gap)
        radius = torch.tensor([cfg.r_uav, cfg.r_adv, -BIG], **f32)[kind]
        self.contact_d = (cfg.r_uav + radius).expand(n_uav, E).unsqueeze(-1)  # [U, E, 1]
        not_self = torch.ones(n_uav, E, **f32)
        not_self[:, :n_uav] -= torch.eye(n_uav, **f32)
        self.not_self = not_self.unsqueeze(-1)
        n = max(E, RANK_PAD)
        self._tie = torch.ones(n, n, **f32).triu(1).unsqueeze(-1)  # [i, j] = 1 if i < j
        self._ranks = torch.arange(n, **f32)
        self.p = torch.zeros(3, E, batch, **f32)
        self.v = torch.zeros(3, E, batch, **f32)
        self.wp = torch.zeros(3, E, batch, **f32)
        self.act = torch.zeros(E, batch, **f32)
        self.steps = torch.zeros(batch, dtype=torch.long, device=device)
        self.noise_seed = torch.zeros(batch, dtype=torch.long, device=device)
        # the spatial step (`SMALL_BLOCK`); ``use_spatial`` overrides the config (tests compare the two)
        self.spatial = cfg.neighbour_search == "blocks" if use_spatial is None else bool(use_spatial)
        self._sel: dict = {}
        self.probe = spatial.PROBE  # blocks a spatial query reads before it falls back to every body
        self.mode = "tables"  # how the last `geometry` ran: "tables", "spatial" (`spatial.knn`) or "streamed"
        self.compiled = False  # the env's step is compiled (`RANK_STREAM`; `UAVEnv` sets it)
        self.geometry()

    # ------------------------------------------------------------------ views and slices
    @property
    def pos(self) -> torch.Tensor:
        """[B, E, 3] view of the positions."""
        return self.p.permute(2, 1, 0)

    @property
    def vel(self) -> torch.Tensor:
        return self.v.permute(2, 1, 0)

    @property
    def active(self) -> torch.Tensor:
        """[B, E] bool."""
        return self.active_of(slice(None))

    def active_of(self, block: slice) -> torch.Tensor:
        """[B, n] bool of the bodies in ``block``, from their rows only (compiled, a bool store costs ~25 ns an element:
        the env's landmark and obstacle masks built from the whole table paid 0.9 ms at B = 1024, `kernel_loops.py`)."""
        return (self.act[block] > 0.5).T

    @property
    def uav(self) -> slice:
        return slice(0, self.U)

    @property
    def obstacles(self) -> slice:
        return slice(self.U, self.U + self.O)

    @property
    def landmarks(self) -> slice:
        return slice(self.U + self.O, self.E)

    # ------------------------------------------------------------------ sampling (reset time)
    def sample_points(self, *shape: int) -> torch.Tensor:
        """Uniform points in the spawn box (task region shrunk by spawn_margin): [B, *shape, 3]."""
        return self.to_spawn_box(torch.rand(self.B, *shape, 3, device=self.device, generator=self.gen))

    def to_spawn_box(self, u: torch.Tensor) -> torch.Tensor:
        """Map uniform [0, 1) samples [..., 3] to the spawn box."""
        span = self.half.view(3) - self.cfg.spawn_margin
        return self.center.view(3) + (2.0 * u - 1.0) * span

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

    # ------------------------------------------------------------------ physics
    def step(self, uav_vel_cmd: torch.Tensor) -> None:
        """Advance one dt. uav_vel_cmd: desired UAV velocities [3, U, B] (m/s)."""
        cfg, U, M = self.cfg, self.U, self.movers
        # (the hash of every non-UAV body, as always: a body's noise depends on its index among them)
        noise = hash_uniform(self.noise_seed, self.steps, self.E - U)[:, : M - U]
        # scripted movers fly to a waypoint at their own speed limit, and pick a new one on arrival
        p, wp, scripted = self.p[:, U:M], self.wp[:, U:M], self.scripted[U:M]
        reached = (norm(wp - p) < 10.0).float() * scripted
        span = self.half - cfg.spawn_margin
        wp = torch.lerp(wp, self.center + (2.0 * noise - 1.0) * span, reached)
        self.wp = torch.cat([self.wp[:, :U], wp, self.wp[:, M:]], dim=1)
        to_wp = wp - p
        wp_cmd = to_wp * (self.v_max[U:M] / norm(to_wp).clamp_min(1e-6)) * scripted
        vel_cmd = torch.cat([uav_vel_cmd, wp_cmd], dim=1)
        acc = (vel_cmd - self.v[:, :M]) / cfg.dt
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
        """MPE-style soft contact, k · margin · softplus(−gap / margin) along the separation: [3,U,B]."""
        cfg = self.cfg
        if cfg.contact_force == 0:
            return torch.zeros_like(self.p[:, : self.U])
        if self.mode != "tables":
            return self._contact_force_selected()
        # (F.softplus, not its log form: on the real gaps, most of them far or masked to 1e9, the log form's
        # exp() lands in subnormals and is 2-4x slower — measured on the env's own tensors, not random ones)
        # UAVs and obstacles only: a landmark's gap is ~BIG, its softplus exactly 0
        c = slice(0, self.U + self.O)

        def force(r: slice) -> torch.Tensor:  # [3, rows, B]
            return _push(*self._pair_entries(r, c), cfg.contact_force * cfg.contact_margin, cfg.contact_margin)

        if (torch.compiler.is_compiling() and 1 < self.U <= PAIRS_ONCE_MAX
                and len(self.row_chunks(self.U + self.O)) == 1):
            return self._contact_force_pairs_once()
        return self.by_rows(self.U + self.O, force, dim=1)

    def _contact_force_pairs_once(self) -> torch.Tensor:
        """`contact_force` (compiled, a small world) with each UAV pair's softplus once: UAV i and UAV (i + s) mod U for
        s = 1 .. U // 2 cover every pair once (twice for s = U / 2, U even, which is then summed without its partner
        term), and the partner's force is the exact negation (p_i − p_j = −(p_j − p_i) in floats; the same norm and
        magnitude), rolled back to its row. The [U, U + O] block's 77 softplus terms at N = 6 become 49: exp and log1p
        are the step's costliest loop (~2.5 ns an element each). The same terms as the tables' form, summed in another
        order (the compiled step's numbers move by float rounding, as they do against the eager step anyway)."""
        cfg, U, O = self.cfg, self.U, self.O
        k, margin = cfg.contact_force * cfg.contact_margin, cfg.contact_margin
        p, act = self.p[:, :U], self.act[:U]
        r_uav = self.contact_d[0, 0, 0]  # a UAV–UAV pair's contact distance
        softplus = torch.nn.functional.softplus
        force = torch.zeros_like(p)
        for s in range(1, U // 2 + 1):
            rel = torch.roll(p, -s, 1) - p  # [3, U, B]: to UAV (i + s) mod U
            d = norm(rel) + (1.0 - torch.roll(act, -s, 0) * act) * BIG
            g = -(rel * (k * softplus(-(d - r_uav) / margin) / d.clamp_min(1e-6)))
            force = force + (g if 2 * s == U else g - torch.roll(g, s, 1))
        if O:
            force = force + _push(*self._pair_entries(self.uav, slice(U, U + O)), k, margin)
        return force

    def _pair_entries(self, rows: slice, cols: slice) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``rel``, ``dist`` and ``gap`` of the UAVs ``rows`` against the bodies ``cols`` [(3,) n, m, B]: the tables'
        entries, or — after a compiled step, which keeps none (`drop_pair_tables`) — the same float operations on the
        positions again (`geometry`'s)."""
        rel = self.rel_to(rows, cols)
        if self.dist is not None:
            return rel, self.dist[rows, cols], self.gap[rows, cols]
        dist = norm(rel) + self.hidden[rows, cols]
        return rel, dist, dist - self.contact_d[rows, cols]

    def _contact_force_selected(self) -> torch.Tensor:
        """`contact_force` from the selected nearest UAVs (``k_agents`` in the spatial step, `CONTACT_K` streamed) and
        every obstacle, every UAV for a crowded UAV: `selected_contact`."""
        cfg = self.cfg
        d_o, gap_o = self._sel["obstacles"]
        return selected_contact(self.p, self.act, *self._sel["uav"], d_o, gap_o, self.contact_d,
                                cfg.contact_force * cfg.contact_margin, cfg.contact_margin, self.mode == "streamed")

    def row_chunks(self, m: int) -> list[slice]:
        """UAV rows in one chunk while the pair tables [U, m, B] hold at most `ONE_PASS` elements, else in chunks of
        at most `PAIR_CHUNK` elements."""
        if self.U * m * self.B <= ONE_PASS:
            return [slice(0, self.U)]
        per = max(1, PAIR_CHUNK // max(m * self.B, 1))
        return [slice(i, min(i + per, self.U)) for i in range(0, self.U, per)] or [slice(0, self.U)]

    def by_rows(self, m: int, fn, dim: int = 0) -> torch.Tensor:
        """``fn(rows)`` over the `row_chunks` of pair tables [U, m, B], joined along ``dim`` (one call: one chunk)."""
        chunks = self.row_chunks(m)
        return fn(chunks[0]) if len(chunks) == 1 else torch.cat([fn(r) for r in chunks], dim)

    def _pair_table(self, fn) -> torch.Tensor:
        """A [U, E, B] table from ``fn(rows)`` over the `row_chunks`, chunk by chunk into one buffer (no joined copy:
        these are the largest tensors of a step)."""
        chunks = self.row_chunks(self.E)
        if len(chunks) == 1:
            return fn(chunks[0])
        out = self.p.new_empty(self.U, self.E, self.B)
        for r in chunks:
            out[r] = fn(r)
        return out

    def drop_pair_tables(self) -> None:
        """Forget this step's all-pairs tables (``rel``, ``dist``, ``gap``) and neighbour features once the step's
        outputs are built. The compiled step calls it last: every tensor a compiled function leaves on an object is
        one more buffer its kernel must write out (the tables are the largest), and none of them is read after the
        step — the next step's contact force builds the entries it needs from the positions again (`contact_force`),
        the same float operations, so the same numbers."""
        if self.mode == "tables":
            self.rel = self.dist = self.gap = None
        self.neighbour_parts = None

    @property
    def neighbours(self) -> torch.Tensor | None:
        """The neighbour part of every UAV's local observation [F, U, B]: the k nearest UAVs', obstacles' and landmarks'
        features (`nearest`), in that order. Scenarios take the three parts (``neighbour_parts``) into their
        observations' one concatenation instead, so that a compiled step writes each part once, straight into the
        observation (this joined copy was one more pass over them); None after a compiled step (`drop_pair_tables`)."""
        return None if self.neighbour_parts is None else torch.cat(self.neighbour_parts, 0)

    # ------------------------------------------------------------------ geometry
    def geometry(self, visibility: bool = True) -> None:
        """Vectors (others − self) and masked distances from every UAV to every body. ``visibility``: recompute which
        pairs see each other (`act` changed: init, reset, start-state copies); a step moves bodies only and reuses
        the last mask, `BIG` on hidden pairs [U, E, B]."""
        cfg, U = self.cfg, self.U
        if self.spatial and not torch.compiler.is_compiling():
            return self._geometry_selected("spatial")
        if STREAM and (U * self.E * self.B > ONE_PASS  # (`streamed`'s ops are opaque to torch.compile: both paths)
                       or (self.compiled and U**3 * self.B > RANK_STREAM)):
            return self._geometry_selected("streamed")
        self.mode, self._sel = "tables", {}
        if visibility or self.hidden is None:  # (None: the spatial or streamed step ran last)
            self.hidden = self._pair_table(
                lambda r: (1.0 - self.act.unsqueeze(0) * self.act[r].unsqueeze(1) * self.not_self[r]) * BIG)
        # the last step's tables go first; the vector table [3, U, E, B] is kept only when built in one pass (else
        # `rel_to` builds the vectors asked for: each element the same subtraction)
        self.rel = self.dist = self.gap = None
        if len(self.row_chunks(self.E)) == 1:
            self.rel = self.p.unsqueeze(1) - self.p[:, :U].unsqueeze(2)
        self.dist = self._pair_table(lambda r: norm(self.rel_to(r, slice(None))) + self.hidden[r])  # [U, E, B]
        self.gap = self.dist - self.contact_d
        self._contact_flags(self.gap.amin(1), self.gap[:, :U].amin(1),
                            self.gap[:, U : U + self.O].amin(1) if self.O else None)
        # neighbour part of every local observation, shared by all groups: [F, U, B]
        self.neighbour_parts = [self.nearest(self.uav, cfg.k_agents, True),
                                self.nearest(self.obstacles, cfg.k_obstacles, True),
                                self.nearest(self.landmarks, cfg.k_landmarks, False)]

    def _contact_flags(self, min_gap: torch.Tensor, uav_gap: torch.Tensor, obstacle_gap: torch.Tensor | None) -> None:
        """Contacts, critical zones and range from each UAV's closest gap over every body, over UAVs and over obstacles
        (None: no obstacles) [U, B] — the same for the all-pairs and the spatial step."""
        act_u = self.act[: self.U]
        self.real_collision = (min_gap <= 0).float() * act_u  # [U, B]
        # the same contacts split by what was hit, and the closest surface-to-surface gap (metres) of each UAV
        self.collision_uav = (uav_gap <= 0).float() * act_u
        self.collision_obstacle = ((obstacle_gap <= 0).float() * act_u if obstacle_gap is not None
                                   else torch.zeros_like(act_u))
        self.min_gap = min_gap + (1.0 - act_u) * BIG
        self.pseudo_collision = (min_gap <= 2 * self.cfg.r_critic).float() * act_u - self.real_collision
        off = ((self.p[:, : self.U] - self.center).abs() - self.half).amax(0) > 0
        self.out_of_range = off.float() * act_u

    def _small_table(self, block: slice, rows: slice | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """The all-pairs ``dist`` and ``gap`` entries of the UAVs ``rows`` (default: all) against a small block
        [n, m, B] (the spatial step's obstacles, a few landmarks), the same float operations as the full tables'."""
        rows = slice(0, self.U) if rows is None else rows
        a = self.act[block].unsqueeze(0) * self.act[rows].unsqueeze(1)
        d = norm(self.p[:, block].unsqueeze(1) - self.p[:, rows].unsqueeze(2)) + (1.0 - a) * BIG
        return d, d - self.contact_d[rows, block]

    def _knn(self, block: slice, k: int) -> tuple[torch.Tensor, torch.Tensor]:
        """The k nearest bodies of ``block`` for every UAV, indices and distances [U, k, B] (the order and distances of
        the all-pairs selection): `spatial.knn` or `streamed.select`, by `mode`."""
        U, same = self.U, block == self.uav
        if self.mode == "streamed":
            me = self.not_self[:, block] if same else None
            return streamed.select(self.p[:, :U], self.act[:U], self.p[:, block], self.act[block], me, k)
        act = self.act > 0.5
        return spatial.knn(self.p[:, :U], self.p[:, block], act[block], act[:U], k, same=same,
                           lo=self.center - self.half, span=2 * self.half, probe=self.probe)

    def _geometry_selected(self, mode: str) -> None:
        """`geometry` without all-pairs tables (`SMALL_BLOCK`, `STREAM`): the same flags, gaps and neighbour
        features, from the k nearest UAVs and landmarks `_knn` selects and small tables of the obstacles."""
        cfg, U = self.cfg, self.U
        self.rel = self.dist = self.gap = self.hidden = None
        self.mode = mode
        sel = self._sel = {"uav": self._knn(self.uav, min(cfg.k_agents if mode == "spatial" else
                                                          max(cfg.k_agents, CONTACT_K), U))}
        gap_u = sel["uav"][1][:, 0] - self.contact_d[:, 0, :]  # the nearest UAV's gap (a gap is monotone in d)
        sel["obstacles"] = self._small_table(self.obstacles)  # (an empty [U, 0, B] table without obstacles)
        gap_o = sel["obstacles"][1].amin(1) if self.O else None
        lm = self.landmarks
        gap_l = None
        if self.L > SMALL_BLOCK or (self.L and mode == "streamed"):  # (a streamed selection costs less than a table)
            sel["landmarks"] = self._knn(lm, min(cfg.k_landmarks, self.L))
            gap_l = sel["landmarks"][1][:, 0] - self.contact_d[:, lm][:, 0]
        else:
            sel["landmark_table"] = self._small_table(lm)
            gap_l = sel["landmark_table"][1].amin(1) if self.L else None
        min_gap = gap_u
        for g in (gap_o, gap_l):
            if g is not None:
                min_gap = torch.minimum(min_gap, g)
        self._contact_flags(min_gap, gap_u, gap_o)
        if mode == "streamed" and not torch.compiler.is_compiling():
            # one compiled pass over the selected bodies' features (gathers, arithmetic, concatenations), where eagerly
            # each op re-reads and writes [c, U, k, B] blocks (N = 256, B = 1024: ~83 ms a step of three eager calls)
            with torch.no_grad():
                self.neighbour_parts = streamed._call("parts", self, sel)
        else:
            self.neighbour_parts = selected_parts(self, sel)

    def nearest(self, block: slice, k: int, with_vel: bool, table=None, selected=None) -> torch.Tensor:
        """Features of the k nearest visible bodies in `block`, for every UAV: [k·(3 [+3] + 1), U, B]
        (body-major: the 7 (or 4) numbers of the nearest body, then of the next one, ...).

        Per body: position relative to the UAV / distance_scale, [relative velocity / v_max, [the 3
        `_contact_features`]], present flag; sorted by distance (invisible bodies last), zero-padded to k.

        Eager mode selects with `torch.topk` (`_topk_select`); under `torch.compile` with `_rank_select`, which
        inductor fuses (topk stays an opaque library call there). Both order ties by index. A block of more than 2k
        bodies builds the k selected bodies' features only (their gathered positions and velocities); a smaller one
        every pair's, then gathers once (fewer ops: what the trainer's small batches pay for) — compiled, by the rank
        selection's one-hot weights rather than by index.

        The spatial step (`SMALL_BLOCK`) passes the block's small pair tables (``table``: dist, gap [U, m, B]) or the
        selection `spatial.knn` made (``selected``: indices, distances [U, >= k, B]); the features are the same.
        """
        cfg, U = self.cfg, self.U
        m = block.stop - block.start
        kk = min(k, m)
        if selected is not None:
            idx, d = selected[0][:, :kk], selected[1][:, :kk]
            gap = d - self.contact_d[:, block][:, :1]  # (a block holds one kind of body: one contact distance)
        else:
            d, gap = table if table is not None else (self.dist[:, block], self.gap[:, block])  # [U, m, B]
        # many bodies (or a selection made): gather the k selected bodies first, then build their features only
        first = selected is not None or (m > 1 and m > 2 * kk)
        # compiled, few bodies, one pass: the features are picked by the rank selection's one-hot weights (a sum over
        # the m bodies, fused into the loops around it) instead of an index gather (scalar loads inside the kernel)
        onehot = None
        if selected is None and m > 1:
            if torch.compiler.is_compiling() and not first and len(self.row_chunks(2 * m)) == 1:
                onehot = self._rank_onehot(d, kk)  # [U, k, m, B]
            else:
                select = self._rank_select if torch.compiler.is_compiling() else self._topk_select
                idx = self.by_rows(2 * m, lambda r: select(d[r], kk))  # [U, k, B] (int64 keys: 2 floats an element)
        if first and selected is None:
            d, gap = torch.gather(d, 1, idx), torch.gather(gap, 1, idx)
        if first:
            i3 = idx.unsqueeze(0).expand(3, -1, -1, -1)
            rel = torch.gather(self.p[:, block].unsqueeze(1).expand(-1, U, -1, -1), 2, i3) - self.p[:, :U].unsqueeze(2)
            vel = torch.gather(self.v[:, block].unsqueeze(1).expand(-1, U, -1, -1), 2, i3)
        else:  # few (at most 2k): every pair's features, then one gather (fewer, larger ops)
            rel, vel = self.rel_to(self.uav, block), self.v[:, block].unsqueeze(1)
        parts = [rel / cfg.distance_scale]  # rel: the same numbers as `self.rel`'s entries either way
        if with_vel:
            w = vel - self.v[:, :U].unsqueeze(2)  # [3, U, m or k, B], m/s
            parts.append(w / cfg.v_max)
            if cfg.contact_features:  # (a block holds one kind of body: one contact distance)
                parts.append(self._contact_features(rel, w, gap, self.contact_d[:, block][:, : d.shape[1]]))
        x = torch.cat(parts + [d.unsqueeze(0)], 0)  # [c, U, m or k, B]; last channel = distance
        if onehot is not None:  # one weight is 1, the others 0 and every feature finite: the gathered numbers
            x = (x.unsqueeze(2) * onehot.unsqueeze(0)).sum(3)  # [c, U, k, B]
        elif m > 1 and not first:
            x = torch.gather(x, 2, idx.unsqueeze(0).expand(x.shape[0], -1, -1, -1))  # [c, U, k, B]
        present = (x[-1] < 0.5 * BIG).float()
        # (x · present and present itself: the numbers of cat([x, 1]) · present, without a ones tensor and a pass more)
        feat = torch.cat([x[:-1] * present, present.unsqueeze(0)], 0)  # [c, U, m', B]
        if feat.shape[2] < k:
            feat = torch.cat([feat, feat.new_zeros(feat.shape[0], U, k - feat.shape[2], self.B)], dim=2)
        return feat.permute(2, 0, 1, 3).reshape(-1, U, self.B)  # [(k c), U, B], body-major

    def _contact_features(self, r: torch.Tensor, w: torch.Tensor, gap: torch.Tensor,
                          contact_d: torch.Tensor) -> torch.Tensor:
        """`WorldConfig.contact_features` of every UAV–body pair [3, U, m, B]: the surface gap now, the smallest gap
        over the next ``contact_horizon`` seconds if both keep their velocities (closest approach of r + w t,
        t in [0, H]), and that time / H; gaps in units of the critical zone's width 2 r_critic, clipped to
        [−1, 2] (beyond it the pair is outside every safety term)."""
        cfg = self.cfg
        H, scale = cfg.contact_horizon, max(2 * cfg.r_critic, 1.0)
        ww = (w * w).sum(0)
        t = (-(r * w).sum(0) / ww.clamp_min(1e-6)).clamp(0.0, H)  # [U, m, B]
        ahead = norm(r + w * t) - contact_d  # the gap at closest approach (hidden bodies: zeroed by `nearest`)
        return torch.stack([(gap / scale).clamp(-1.0, 2.0), (ahead / scale).clamp(-1.0, 2.0), t / H], 0)

    @staticmethod
    def _topk_select(d: torch.Tensor, k: int) -> torch.Tensor:
        """Indices [U, k, B] of the k smallest of d [U, m, B] >= 0, ties by index: `torch.topk` on int64 keys (the
        distance's float32 bits, monotone for non-negative floats, then the index). `torch.topk` on the distances
        themselves does not order ties by index (two UAVs at one place came out in either order)."""
        m = d.shape[1]
        shift = max(m - 1, 1).bit_length()
        # (x * 2^shift + index: the shift and the or themselves, bit for bit; this torch's CPU `<<` on int64 is ~5x
        # slower than its multiply — 30 against 6.5 ms on a [48, 48, 1024] table)
        key = d.view(torch.int32).to(torch.int64) * (1 << shift) + torch.arange(m, device=d.device).view(1, m, 1)
        return torch.topk(key, k, dim=1, largest=False, sorted=True).values & ((1 << shift) - 1)

    def _rank_onehot(self, d: torch.Tensor, k: int) -> torch.Tensor:
        """[U, k, m, B]: 1 where body j of d [U, m, B] is the (r+1)-th smallest, ties by index, else 0, by rank:
        rank_j = #{i : d_i < d_j, or d_i = d_j and i < j}; pointwise + reductions only."""
        m = d.shape[1]
        # the i side padded to RANK_PAD bodies at +inf (never below nor equal to a body j that is there, so the ranks
        # are unchanged): inductor unrolls a sum of fewer than 8 terms into pointwise code and then inlines it into
        # each of its uses — the rank of every body recomputed for every feature of every pick (c · k · m² compares;
        # 14% of the compiled N = 6 step); a sum of 8 is a reduction, kept in a buffer and read
        P = max(m, RANK_PAD)
        di = d if P == m else torch.cat([d, d.new_full((d.shape[0], P - m, d.shape[2]), float("inf"))], 1)
        di, dj = di.unsqueeze(2), d.unsqueeze(1)  # [U, P(i), 1, B], [U, 1, m(j), B]
        rank = ((di < dj).float() + (di == dj).float() * self._tie[:P, :m]).sum(1)  # [U, m, B]
        return (rank.unsqueeze(1) == self._ranks[:k].view(k, 1, 1)).float()

    def _rank_select(self, d: torch.Tensor, k: int) -> torch.Tensor:
        """Indices [U, k, B] of the k smallest of d [U, m, B] (`_rank_onehot`'s picks)."""
        m = d.shape[1]
        return (self._rank_onehot(d, k) * self._ranks[:m].view(1, 1, m, 1)).sum(2).long()

    def nearest_landmark(self) -> torch.Tensor:
        """Index of the nearest visible landmark of every UAV [U, B] (the first on ties, as ``argmin``).

        amin + a masked index min: ``argmin`` over a middle dim of these batch-last shapes is ~6x slower on CPU
        (measured on the env's own [7, 6, 1024] distances, 1 thread: 0.83-1.54 vs 0.13-0.23 ms). The spatial step: the
        first of its selection (ordered by distance, then index: the same landmark)."""
        if self.dist is None:
            if "landmarks" in self._sel:
                return self._sel["landmarks"][0][:, 0]
            d = self._sel["landmark_table"][0]
        else:
            d = self.dist[:, self.landmarks]  # [U, L, B]
        m = d.amin(1, keepdim=True)
        L = d.shape[1]
        idx = torch.arange(L, device=d.device, dtype=d.dtype).view(1, L, 1)
        return torch.where(d == m, idx, float(L)).amin(1).long()

    def rel_to(self, rows, cols) -> torch.Tensor:
        """Vectors (other − self) from each UAV of ``rows`` to each body of ``cols`` (slices or indices):
        [3, n, m, B] (an index drops its dim). Scenarios read pairs through this and `dist_to`, not the tables."""
        if self.rel is not None:
            return self.rel[:, rows, cols]
        r = rows if isinstance(rows, slice) else slice(rows, rows + 1)
        c = cols if isinstance(cols, slice) else slice(cols, cols + 1)
        rel = self.p[:, c].unsqueeze(1) - self.p[:, r].unsqueeze(2)  # the entries `rel` would hold, bit for bit
        if not isinstance(cols, slice):
            rel = rel.squeeze(2)
        return rel if isinstance(rows, slice) else rel.squeeze(1)

    def dist_to(self, rows, cols) -> torch.Tensor:
        """Distances from each UAV of ``rows`` to each body of ``cols``, BIG where either is inactive: [n, m, B]."""
        if self.dist is None:
            raise RuntimeError(f"World.dist_to: this world keeps no all-pairs tables now ({self.mode}: the spatial "
                               "search, a world past ONE_PASS pair entries, or the end of a compiled step, which drops "
                               "them); inside a step read neighbours through nearest / closest_uav, after one call "
                               "geometry() first")
        return self.dist[rows, cols]

    def closest_uav(self, rows: slice, block: slice) -> torch.Tensor:
        """Distance from each body of ``block`` to the closest visible UAV of ``rows`` [m, B] (BIG or more if none):
        ``dist_to(rows, block).amin(0)``, from `spatial.knn` in the spatial step (the same float distances)."""
        if self.dist is not None:
            return self.dist[rows, block].amin(0)
        if self.mode == "streamed":
            return streamed.closest(self.p[:, rows], self.act[rows], self.p[:, block], self.act[block])
        if rows.stop - rows.start <= SMALL_BLOCK:  # few UAVs: their table [n, m, B]
            return self._small_table(block, rows)[0].amin(0)
        # (p_uav − p_body: the all-pairs entry's negation, bit for bit, so the same norm)
        act = self.act > 0.5
        return spatial.knn(self.p[:, block], self.p[:, rows], act[rows], act[block], 1, lo=self.center - self.half,
                           span=2 * self.half, probe=self.probe)[1][:, 0]

    def vec_to(self, rows: slice, block: slice, idx: torch.Tensor) -> torch.Tensor:
        """Vector from each UAV in `rows` to body ``block[idx]``: idx [n, B] -> [3, n, B]."""
        # the chosen bodies' positions first, then the subtraction `rel_to` would make: its entries, bit for bit
        return self.pick(self.p[:, block], idx) - self.p[:, rows]

    @staticmethod
    def pick(x: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
        """``x[..., idx[i, b], b]`` for x [..., m, B] and idx [n, B] in [0, m): [..., n, B]. Compiled, a block of at
        most `RANK_PAD` bodies is picked by one-hot weights (a sum of m products, one of them by 1 and the rest by 0:
        the gathered numbers for finite x, every non-zero bit for bit, a -0 as +0), which Inductor fuses into the
        loops around it — its bounds-checked scalar gathers cost ~9 ns an element in the B = 1024 step
        (experiments/kernel_loops.py); eagerly, a gather."""
        m = x.shape[-2]
        if torch.compiler.is_compiling() and m <= RANK_PAD:
            onehot = (idx.unsqueeze(1) == torch.arange(m, device=idx.device).view(m, 1)).to(x.dtype)  # [n, m, B]
            return (x.unsqueeze(-3) * onehot).sum(-2)
        lead = x.shape[:-2]
        index = idx.view((1,) * len(lead) + idx.shape).expand(*lead, *idx.shape)
        return torch.gather(x, len(lead), index)

    # ------------------------------------------------------------------ shared reward terms
    def safety_reward(self, rows: slice) -> torch.Tensor:
        """r_s + r_c + r_o (eqs. 16, 17, 19) for the UAVs in `rows`: [n, B]."""
        cfg = self.cfg
        return (cfg.r_step + cfg.r_col * self.real_collision[rows]
                + cfg.r_pseudo * self.pseudo_collision[rows] + cfg.r_out * self.out_of_range[rows])

    def flight_reward(self, rows: slice, goal_dist: torch.Tensor) -> torch.Tensor:
        """Eq. 20, r = r_g + r_s + r_c + r_a + r_o, with r_g = −d / distance_scale to the UAV's goal;
        goal_dist [U, B] holds every UAV's distance to its goal (the `rows` are taken from it)."""
        cfg = self.cfg
        d = goal_dist[rows]
        r_a = cfg.r_arr * (d <= cfg.d_aim).float()
        if cfg.arrival_needs_margin:  # outside every critical zone: real + pseudo = (min gap <= 2 r_critic)
            r_a = r_a * (1.0 - self.real_collision[rows] - self.pseudo_collision[rows])
        elif cfg.arrival_needs_clearance:
            r_a = r_a * (1.0 - self.real_collision[rows])
        return -d / cfg.distance_scale + r_a + self.safety_reward(rows)
