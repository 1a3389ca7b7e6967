"""The ``streamed`` neighbour search: no all-pairs tables, only each UAV's k nearest UAVs and landmarks (`knn`: the
tables' bodies, order and distances), a small pair table of the obstacles and the contact force `selected_contact`."""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch

from . import streamed
from .kinematics import norm
from .tables import BIG, push

if TYPE_CHECKING:
    from .world import World

CONTACT_K = 3  # UAVs the streamed step selects for each UAV's contact force at least (k_agents if more)
CONTACT_REACH = 20.0  # contact margins within which a UAV's last selected UAV makes it crowded: it sums every UAV
CROWDED = 0.25  # share of crowded (UAV, env) pairs past which `streamed.contact`'s tiles beat each crowded row


def contact_terms(p_u: torch.Tensor, idx: torch.Tensor | None, d: torch.Tensor | None, gap: torch.Tensor | None,
                  p_o: torch.Tensor | None, d_o: torch.Tensor, gap_o: torch.Tensor, scale: float,
                  margin: float) -> tuple[torch.Tensor, torch.Tensor | None]:
    """`selected_contact`'s dense terms (one compiled kernel): the force [3, U, B] on the UAVs p_u from their selected
    UAVs (idx, d, gap [U, k, B]; None: the tiles hold them) and every obstacle (p_o [3, O, B], d_o, gap_o; None: no
    obstacles), and the obstacles' part alone, which a crowded UAV's row adds to its own."""
    q = p_u.unsqueeze(2)
    f_o = None if p_o is None else push(p_o.unsqueeze(1) - q, d_o, gap_o, scale, margin)
    if idx is None:
        return f_o, f_o
    U = p_u.shape[1]
    rel = torch.gather(p_u.unsqueeze(1).expand(-1, U, -1, -1), 2, idx.unsqueeze(0).expand(3, -1, -1, -1)) - q
    force = push(rel, d, gap, scale, margin)  # [3, U, B]
    return (force if f_o is None else force + f_o), f_o


streamed.register("contact_terms", contact_terms)


@torch.library.custom_op("smaddpg_trl::selected_contact", mutates_args=())
def selected_contact(p: torch.Tensor, act: torch.Tensor, idx: torch.Tensor, d: torch.Tensor, d_o: torch.Tensor,
                     gap_o: torch.Tensor, contact_d: torch.Tensor, scale: float, margin: float,
                     compiled: bool) -> torch.Tensor:
    """The contact force [3, U, B] on the UAVs from their selected UAVs (idx, d [U, k, B]), every UAV for a crowded
    one (`streamed.contact_rows`; a crowded world: `streamed.contact`'s tiles) and every obstacle (d_o, gap_o
    [U, O, B]). A custom op (one node in a compiled step): crowding is data."""
    U, O = idx.shape[0], d_o.shape[1]
    gap = d - contact_d[:, :1]
    crowd_q = crowd_b = idx.new_empty(0)  # (every UAV selected: none crowded)
    tiles = None
    cd = float(contact_d[0, 0, 0])
    if d.shape[1] < U:  # some UAVs left out: those near enough to matter get every UAV
        crowded = (gap[:, -1] < CONTACT_REACH * margin) & (act[:U] > 0.5)
        crowd_q, crowd_b = crowded.nonzero(as_tuple=True)
        if len(crowd_q) > CROWDED * U * p.shape[2]:  # every pair of UAVs within reach
            tiles = streamed.contact(p[:, :U], act[:U], cd, scale, margin, CONTACT_REACH, compiled)
            crowd_q = crowd_b = idx.new_empty(0)
    p_o = p[:, U : U + O] if O else None
    if tiles is None:  # the selected UAVs' and the obstacles' terms
        force, f_o = streamed.call("contact_terms", p[:, :U], idx, d, gap, p_o, d_o, gap_o, scale, margin,
                                   compiled=compiled)
    else:  # (the obstacles' terms eagerly: a crowded world's tiles cost far more)
        f_o = contact_terms(p[:, :U], None, None, None, p_o, d_o, gap_o, scale, margin)[1]
        force = tiles if f_o is None else tiles + f_o
    if len(crowd_q):  # the crowded UAVs against every UAV
        rows = streamed.contact_rows(p[:, :U], act[:U], crowd_q, crowd_b, cd, scale, margin, compiled)
        force[:, crowd_q, crowd_b] = rows if f_o is None else rows + f_o[:, crowd_q, crowd_b]
    return force


@selected_contact.register_fake
def _(p, act, idx, d, d_o, gap_o, contact_d, scale, margin, compiled):
    return p.new_empty((3, idx.shape[0], p.shape[2]))


def parts(w: World, sel: dict, fused: bool) -> list[torch.Tensor]:
    """The three `World.neighbour_parts` (UAVs, obstacles, landmarks) from the selection ``sel``."""
    cfg = w.cfg
    return [w.nearest(w.uav, cfg.k_agents, True, selected=sel["uav"], fused=fused),
            w.nearest(w.obstacles, cfg.k_obstacles, True, table=sel["obstacles"], fused=fused),
            w.nearest(w.landmarks, cfg.k_landmarks, False, table=sel.get("landmark_table"),
                      selected=sel.get("landmarks"), fused=fused)]


streamed.register("parts", parts)


def geometry(w: World) -> None:
    """`World.geometry` from the nearest UAVs and landmarks `knn` selects and a small table of the obstacles."""
    cfg, U, s = w.cfg, w.U, w.search
    w.rel = w.dist = w.gap = w.hidden = None
    sel = w._sel = {"uav": knn(w, w.uav, min(max(cfg.k_agents, CONTACT_K), U))}
    gap_u = sel["uav"][1][:, 0] - w.contact_d[:, 0, :]  # the nearest UAV's gap (a gap is monotone in d)
    sel["obstacles"] = small_table(w, w.obstacles)  # (an empty [U, 0, B] table without obstacles)
    gap_o = sel["obstacles"][1].amin(1) if w.O else None
    min_gap = gap_u if gap_o is None else torch.minimum(gap_u, gap_o)
    lm = w.landmarks
    if w.L:  # (a streamed selection costs less than a table)
        sel["landmarks"] = knn(w, lm, min(cfg.k_landmarks, w.L))
        min_gap = torch.minimum(min_gap, sel["landmarks"][1][:, 0] - w.contact_d[:, lm][:, 0])
    else:
        sel["landmark_table"] = small_table(w, lm)  # (empty)
    w.contact_flags(min_gap, gap_u, gap_o)
    if not s.fused:
        with torch.no_grad():  # one compiled pass over the selected bodies' features
            w.neighbour_parts = streamed.call("parts", w, sel, s.compile_kernels, compiled=s.compile_kernels)
    else:
        w.neighbour_parts = parts(w, sel, s.fused)


def small_table(w: World, block: slice) -> tuple[torch.Tensor, torch.Tensor]:
    """The all-pairs ``dist`` and ``gap`` entries [U, m, B] of every UAV against a small block."""
    a = w.act[block].unsqueeze(0) * w.act[w.uav].unsqueeze(1)
    d = norm(w.p[:, block].unsqueeze(1) - w.p[:, w.uav].unsqueeze(2)) + (1.0 - a) * BIG
    return d, d - w.contact_d[w.uav, block]


def knn(w: World, block: slice, k: int) -> tuple[torch.Tensor, torch.Tensor]:
    """The k nearest bodies of ``block`` for every UAV, indices and distances [U, k, B], as the tables select them."""
    me = w.not_self[:, block] if block == w.uav else None
    return streamed.select(w.p[:, : w.U], w.act[: w.U], w.p[:, block], w.act[block], me, k, w.search.compile_kernels)


def contact_force(w: World) -> torch.Tensor:
    """`World.contact_force` from the selected nearest UAVs and every obstacle: `selected_contact`."""
    cfg, s = w.cfg, w.search
    d_o, gap_o = w._sel["obstacles"]
    return selected_contact(w.p, w.act, *w._sel["uav"], d_o, gap_o, w.contact_d, cfg.contact_force * cfg.contact_margin,
                            cfg.contact_margin, s.compile_kernels)


def warm(w: World) -> None:
    """Compile the streamed contact kernels on this world's shapes now, so that no step compiles."""
    cfg, U = w.cfg, w.U
    if not w.search.compile_kernels or cfg.contact_force == 0:
        return
    scale, margin, cd = cfg.contact_force * cfg.contact_margin, cfg.contact_margin, float(w.contact_d[0, 0, 0])
    with torch.no_grad():  # (as the step runs)
        contact_force(w)
        if w._sel["uav"][1].shape[1] < U:  # some UAVs left out: a step may find crowded ones
            two = torch.zeros(2, dtype=torch.long, device=w.device)
            streamed.contact_rows(w.p[:, :U], w.act[:U], two, two, cd, scale, margin)
            streamed.contact(w.p[:, :U], w.act[:U], cd, scale, margin, CONTACT_REACH)
