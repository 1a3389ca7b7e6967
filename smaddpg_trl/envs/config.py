"""World configuration: the paper's physical and reward constants, in SI units (metres, seconds). Defaults follow
its Table 2 (kinematic limits) and §5.2 (rewards); where it is silent, the field says why."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Literal, get_args

NeighbourSearch = Literal["auto", "tables", "chunked", "streamed", "spatial"]


@dataclass
class WorldConfig:
    # --- time and episode -------------------------------------------------------------------------
    dt: float = 1.0
    """Step length in seconds (the paper's Δt). 1 s with v_max 10 m/s gives 400 m per episode."""
    max_steps: int = 40
    """S_max: steps per episode (Table 1); episodes end by truncation."""

    # --- kinematic limits (Table 2, eq. 15) -------------------------------------------------------
    v_max: float = 10.0
    """Maximum speed of a UAV, m/s (norm of the full 3D velocity)."""
    a_max: float = 3.0
    """Maximum acceleration of a UAV, m/s² (norm of the full 3D acceleration)."""
    h_min: float = 100.0
    """Lowest allowed altitude, m (0.1 km)."""
    h_max: float = 9200.0
    """Highest allowed altitude, m (9.2 km)."""
    theta_max_deg: float = 60.0
    """Turning angle limit between consecutive horizontal displacements, degrees (eq. 13)."""
    psi_max_deg: float = 45.0
    """Climb / descent angle limit, degrees (eq. 14)."""
    heading_eps: float = 1e-3
    """Horizontal speed (m/s) below which a UAV has no heading (eq. 13 is undefined) and may turn freely."""

    # --- task region ------------------------------------------------------------------------------
    arena_center: tuple[float, float, float] = (0.0, 0.0, 150.0)
    """Centre of the task region, m. Its floor (z = 100 m) coincides with h_min."""
    arena_half_extent: tuple[float, float, float] = (100.0, 100.0, 50.0)
    """Half sizes of the task region, m: the longest start-to-target distance, 300 m, takes ~32 steps (< S_max)."""
    spawn_margin: float = 10.0
    """Entities spawn at least this far inside the task region, m."""

    # --- bodies -----------------------------------------------------------------------------------
    r_uav: float = 3.0
    """UAV sphere radius, m."""
    r_aim: float = 7.0
    """Effective radius of a landmark/target cube, m; a UAV has arrived when d <= r_uav + r_aim."""
    r_adv: float = 8.0
    """Air obstacle sphere radius, m."""
    r_critic: float = 5.0
    """Width of the critical zone around bodies, m: D_critic = D_col + 2 r_critic (eq. 17)."""
    mass: float = 1.0
    """UAV mass, kg; a collision force f adds f / m to the commanded acceleration."""
    contact_force: float = 1.0
    """Stiffness of the soft contact force (MPE-style softplus penetration), N per m of overlap."""
    contact_margin: float = 0.5
    """Softness of the contact force, m."""

    # --- obstacles and targets --------------------------------------------------------------------
    n_obstacles: int = 4
    """Active air obstacles per env."""
    max_obstacles: int | None = None
    """Obstacle capacity (tensor size), >= n_obstacles; None means n_obstacles."""
    obstacle_speed: float = 4.0
    """Speed limit of the scripted obstacles, m/s; they obey the same kinematics as UAVs."""
    obstacle_accel: float = 2.0
    """Acceleration limit of the scripted obstacles, m/s²."""
    moving_targets: bool = False
    """If True, landmarks/targets wander like obstacles (off for the MPE-style scenarios)."""
    target_speed: float = 2.0
    """Speed limit of moving targets, m/s."""

    # --- rewards (eqs. 16–20) ---------------------------------------------------------------------
    distance_scale: float = 100.0
    """Distance unit of rewards and observations, m: the paper's constants keep their weight against r_g."""
    r_step: float = -0.1
    """r_s: reward per step (eq. 16's companion term)."""
    r_pseudo: float = -10.0
    """Pseudo-collision (critical zones overlap), eq. 17."""
    r_col: float = -20.0
    """Real collision, eq. 17."""
    r_arr: float = 30.0
    """Arrival at the target area, eq. 18."""
    r_out: float = -2.0
    """Out of the task region, eq. 19."""
    arrival_needs_clearance: bool = False
    """Pay eq. 18's arrival term only to a UAV in no real contact this step. Off (the paper's sum): a contact inside
    the target still pays r_arr + r_col = +10, so holding the target through a contact beats leaving it."""
    safety_terms: bool = True
    """Add r_s, r_c and r_o to the MPE-style task rewards of `deception` and `communication`."""
    adversary_contacts: bool = False
    """`deception` without ``safety_terms``: the adversary still pays eq. 17's real-contact term r_col (not the
    pseudo-collision term, which would fine it for sharing the goal). Off: MPE's collision-free reward."""

    # --- observation ------------------------------------------------------------------------------
    k_agents: int = 3
    """Nearest other UAVs in a local observation."""
    k_obstacles: int = 4
    """Nearest obstacles in a local observation."""
    k_landmarks: int = 4
    """Nearest landmarks in a local observation."""
    neighbour_search: NeighbourSearch = "auto"
    """How the world finds neighbours, contacts and gaps (`envs.search`): ``auto`` (tables up to 2M pair entries, else
    streamed), ``tables``, ``streamed`` (aliases ``chunked``, ``spatial``, ``blocks``; forces differ below 1e-8 N)."""

    # --- checks -----------------------------------------------------------------------------------
    validate_actions: bool = True
    """Raise on NaN/Inf actions (one host sync per step; turn off for raw speed on CUDA)."""

    extra: dict = field(default_factory=dict)  # scenario-specific values (validated by the scenario)

    @property
    def theta_max(self) -> float:
        return math.radians(self.theta_max_deg)

    @property
    def psi_max(self) -> float:
        return math.radians(self.psi_max_deg)

    @property
    def obstacle_capacity(self) -> int:
        return self.n_obstacles if self.max_obstacles is None else self.max_obstacles

    @property
    def d_aim(self) -> float:
        return self.r_uav + self.r_aim

    @classmethod
    def field_names(cls) -> set[str]:
        return {f.name for f in fields(cls)} - {"extra"}

    def validate(self) -> None:
        """Raise a `ValueError` naming the first field outside its range; resolve ``neighbour_search``'s aliases."""
        for name in ["dt", "v_max", "a_max", "r_uav", "r_aim", "r_adv", "mass", "distance_scale", "obstacle_speed",
                     "obstacle_accel", "target_speed", "contact_margin"]:
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)!r}")
        for name in ["r_critic", "contact_force", "spawn_margin", "heading_eps"]:
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)!r}")
        for name, lo in [("max_steps", 1), ("n_obstacles", 0), ("k_agents", 1), ("k_obstacles", 1), ("k_landmarks", 1)]:
            if not (isinstance(getattr(self, name), int) and getattr(self, name) >= lo):
                raise ValueError(f"{name} must be an integer >= {lo}, got {getattr(self, name)!r}")
        if not 0 < self.theta_max_deg <= 90:
            raise ValueError(f"theta_max_deg must be in (0, 90], got {self.theta_max_deg!r}")
        if not 0 < self.psi_max_deg < 90:
            raise ValueError(f"psi_max_deg must be in (0, 90), got {self.psi_max_deg!r}")
        if not self.h_min < self.h_max:
            raise ValueError(f"h_min ({self.h_min}) must be < h_max ({self.h_max})")
        for name in ["arena_center", "arena_half_extent"]:
            if len(getattr(self, name)) != 3:
                raise ValueError(f"{name} must have 3 components, got {getattr(self, name)!r}")
        if min(self.arena_half_extent) <= self.spawn_margin:
            raise ValueError(f"arena_half_extent {self.arena_half_extent} must exceed spawn_margin {self.spawn_margin}")
        z_lo = self.arena_center[2] - self.arena_half_extent[2] + self.spawn_margin
        z_hi = self.arena_center[2] + self.arena_half_extent[2] - self.spawn_margin
        if z_lo < self.h_min or z_hi > self.h_max:
            raise ValueError(f"the spawn altitudes [{z_lo}, {z_hi}] m must lie inside [h_min, h_max] = "
                             f"[{self.h_min}, {self.h_max}] m; move arena_center or change the limits")
        if (cap := self.max_obstacles) is not None and not (isinstance(cap, int) and cap >= self.n_obstacles):
            raise ValueError(f"max_obstacles must be an integer >= n_obstacles={self.n_obstacles} (or None), "
                             f"got {cap!r}")
        for f in fields(self):  # a switch takes true or false, not a truthy string such as "maybe"
            if f.type == "bool" and not isinstance(getattr(self, f.name), bool):
                raise ValueError(f"{f.name} must be true or false, got {getattr(self, f.name)!r}")
        # aliases that a stored run's world overrides may carry
        self.neighbour_search = {"all_pairs": "auto", "blocks": "spatial"}.get(self.neighbour_search,
                                                                             self.neighbour_search)
        if self.neighbour_search not in get_args(NeighbourSearch):
            raise ValueError(f"neighbour_search must be one of {list(get_args(NeighbourSearch))}, "
                             f"got {self.neighbour_search!r}")
