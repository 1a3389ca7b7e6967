"""The ``tables`` neighbour search: every UAV–body distance in [U, E, B] tables, built in one pass.

Also what every strategy shares: the soft contact term (`push`) and the k-nearest features (`nearest`). A compiled
step (`Search.fused`) selects by rank and picks by one-hot weights (Inductor fuses them); eager uses `torch.topk`."""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch

from .kinematics import norm

if TYPE_CHECKING:
    from .world import World

BIG = 1e9  # distance of an invisible pair, in every world module (finite, so float masks never meet inf · 0)
PAIRS_ONCE_MAX = 16  # UAVs up to which the compiled tables step takes each UAV pair's contact term once (unrolled)
RANK_PAD = 8  # `rank_onehot` pads its comparisons to this many bodies: Inductor's `unroll_reductions_threshold`


def push(rel: torch.Tensor, d: torch.Tensor, gap: torch.Tensor, scale: float, margin: float,
         dim: int = 2) -> torch.Tensor:
    """The soft contact force of the pairs (rel [3, U, m, B], d, gap [U, m, B]) summed over ``dim``, ``scale`` =
    contact_force · contact_margin (`F.softplus`: a log form's exp() of far gaps lands in slow subnormals)."""
    mag = scale * torch.nn.functional.softplus(-gap / margin)
    return -(rel * (mag / d.clamp_min(1e-6))).sum(dim)


def geometry(w: World, visibility: bool) -> None:
    """`World.geometry` from tables of the vectors (others − self) and distances (`BIG` on hidden pairs, remasked when
    ``visibility``) from every UAV to every body [(3,) U, E, B]."""
    cfg, U, O = w.cfg, w.U, w.O
    w._sel = {}
    if visibility or w.hidden is None:
        w.hidden = (1.0 - w.act.unsqueeze(0) * w.act[:U].unsqueeze(1) * w.not_self) * BIG
    w.rel = w.dist = w.gap = None  # (the last step's tables go first)
    w.rel = w.p.unsqueeze(1) - w.p[:, :U].unsqueeze(2)
    w.dist = norm(w.rel) + w.hidden  # [U, E, B]
    w.gap = w.dist - w.contact_d
    w.contact_flags(w.gap.amin(1), w.gap[:, :U].amin(1), w.gap[:, U : U + O].amin(1) if O else None)
    w.neighbour_parts = [w.nearest(w.uav, cfg.k_agents, True), w.nearest(w.obstacles, cfg.k_obstacles, True),
                         w.nearest(w.landmarks, cfg.k_landmarks, False)]


def pair_entries(w: World, rows: slice, cols: slice) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """``rel``, ``dist`` and ``gap`` [(3,) n, m, B] of UAVs ``rows`` against bodies ``cols``: the tables' entries."""
    rel = w.rel_to(rows, cols)
    if w.dist is not None:
        return rel, w.dist[rows, cols], w.gap[rows, cols]
    dist = norm(rel) + w.hidden[rows, cols]
    return rel, dist, dist - w.contact_d[rows, cols]


def contact_force(w: World) -> torch.Tensor:
    """Every UAV's soft contact force [3, U, B] from every UAV and obstacle (a landmark's softplus is exactly 0)."""
    cfg = w.cfg
    if w.search.fused and 1 < w.U <= PAIRS_ONCE_MAX:
        return pairs_once(w)
    return push(*pair_entries(w, w.uav, slice(0, w.U + w.O)), cfg.contact_force * cfg.contact_margin,
                cfg.contact_margin)


def pairs_once(w: World) -> torch.Tensor:
    """`contact_force` (compiled, a small world) with each UAV pair's softplus once: UAV i and (i + s) mod U for
    s = 1 .. U // 2 cover every pair (s = U / 2, U even, twice: no partner term); the partner's force is the exact
    negation, rolled back to its row. The rows' terms, summed in another order."""
    cfg, U, O = w.cfg, w.U, w.O
    k, margin = cfg.contact_force * cfg.contact_margin, cfg.contact_margin
    p, act = w.p[:, :U], w.act[:U]
    r_uav = w.contact_d[0, 0, 0]  # a UAV–UAV pair's contact distance
    force = torch.zeros_like(p)
    for s in range(1, U // 2 + 1):
        rel = torch.roll(p, -s, 1) - p  # [3, U, B]: to UAV (i + s) mod U
        d = norm(rel) + (1.0 - torch.roll(act, -s, 0) * act) * BIG
        g = -(rel * (k * torch.nn.functional.softplus(-(d - r_uav) / margin) / d.clamp_min(1e-6)))
        force = force + (g if 2 * s == U else g - torch.roll(g, s, 1))
    if O:
        force = force + push(*pair_entries(w, w.uav, slice(U, U + O)), k, margin)
    return force


def nearest(w: World, block: slice, k: int, with_vel: bool, table=None, selected=None,
            fused: bool | None = None) -> torch.Tensor:
    """`World.nearest`: features of the k nearest visible bodies in `block` for every UAV [k·(3 [+3] + 1), U, B],
    body-major, by distance (ties by index), zero-padded to k: rel. position / distance_scale, [rel. velocity / v_max],
    present flag. Without tables: small pair tables ``table`` (dist, gap) or ``selected`` (indices, dist)."""
    cfg, U = w.cfg, w.U
    fused = w.search.fused if fused is None else fused
    m = block.stop - block.start
    kk = min(k, m)
    if selected is not None:
        idx, d = selected[0][:, :kk], selected[1][:, :kk]
    else:
        d = table[0] if table is not None else w.dist[:, block]  # [U, m, B]
    # many bodies (or a selection made): gather the k selected bodies first, then build their features only
    first = selected is not None or (m > 1 and m > 2 * kk)
    # fused, few bodies: pick the features by the rank selection's one-hot weights, not an index gather
    onehot, chunks = None, w.row_chunks(2 * m)  # (int64 keys: 2 floats an element)
    if selected is None and m > 1:
        if fused and not first and len(chunks) == 1:
            onehot = rank_onehot(w, d, kk)  # [U, k, m, B]
        else:
            select = (lambda x, n: rank_select(w, x, n)) if fused else topk_select
            found = [select(d[r], kk) for r in chunks]
            idx = found[0] if len(found) == 1 else torch.cat(found, 0)  # [U, k, B]
    if first and selected is None:
        d = torch.gather(d, 1, idx)
    if first:
        i3 = idx.unsqueeze(0).expand(3, -1, -1, -1)
        rel = torch.gather(w.p[:, block].unsqueeze(1).expand(-1, U, -1, -1), 2, i3) - w.p[:, :U].unsqueeze(2)
        vel = torch.gather(w.v[:, block].unsqueeze(1).expand(-1, U, -1, -1), 2, i3)
    else:  # few (at most 2k): every pair's features, then one gather (fewer, larger ops)
        rel, vel = w.rel_to(w.uav, block), w.v[:, block].unsqueeze(1)
    parts = [rel / cfg.distance_scale]  # rel: the same numbers as the tables' entries either way
    if with_vel:
        parts.append((vel - w.v[:, :U].unsqueeze(2)) / cfg.v_max)  # [3, U, m or k, B]
    x = torch.cat(parts + [d.unsqueeze(0)], 0)  # [c, U, m or k, B]; last channel = distance
    if onehot is not None:  # one weight is 1, the others 0 and every feature finite: the gathered numbers
        x = (x.unsqueeze(2) * onehot.unsqueeze(0)).sum(3)  # [c, U, k, B]
    elif m > 1 and not first:
        x = torch.gather(x, 2, idx.unsqueeze(0).expand(x.shape[0], -1, -1, -1))  # [c, U, k, B]
    present = (x[-1] < 0.5 * BIG).float()
    # (x · present and present itself: the numbers of cat([x, 1]) · present, without a ones tensor and a pass more)
    feat = torch.cat([x[:-1] * present, present.unsqueeze(0)], 0)  # [c, U, m', B]
    if feat.shape[2] < k:
        feat = torch.cat([feat, feat.new_zeros(feat.shape[0], U, k - feat.shape[2], w.B)], dim=2)
    return feat.permute(2, 0, 1, 3).reshape(-1, U, w.B)  # [(k c), U, B], body-major


def topk_select(d: torch.Tensor, k: int) -> torch.Tensor:
    """Indices [U, k, B] of the k smallest of d [U, m, B] >= 0, ties by index: `torch.topk` on int64 keys."""
    m = d.shape[1]
    shift = max(m - 1, 1).bit_length()
    # (key: the float's bits · 2^shift + index, a shift and an or bit for bit; torch's CPU int64 multiply beats `<<`)
    key = d.view(torch.int32).to(torch.int64) * (1 << shift) + torch.arange(m, device=d.device).view(1, m, 1)
    return torch.topk(key, k, dim=1, largest=False, sorted=True).values & ((1 << shift) - 1)


def rank_onehot(w: World, d: torch.Tensor, k: int) -> torch.Tensor:
    """[U, k, m, B]: 1 where body j of d [U, m, B] is the (r+1)-th smallest, ties by index, else 0, from
    rank_j = #{i : d_i < d_j, or d_i = d_j and i < j}: pointwise ops and reductions only."""
    m = d.shape[1]
    # the i side padded to RANK_PAD bodies at +inf (ranks unchanged): Inductor inlines a shorter sum into every use,
    # recomputing each rank per feature; a sum of RANK_PAD is kept in a buffer
    P = max(m, RANK_PAD)
    di = d if P == m else torch.cat([d, d.new_full((d.shape[0], P - m, d.shape[2]), float("inf"))], 1)
    di, dj = di.unsqueeze(2), d.unsqueeze(1)  # [U, P(i), 1, B], [U, 1, m(j), B]
    rank = ((di < dj).float() + (di == dj).float() * w._tie[:P, :m]).sum(1)  # [U, m, B]
    return (rank.unsqueeze(1) == w._ranks[:k].view(k, 1, 1)).float()


def rank_select(w: World, d: torch.Tensor, k: int) -> torch.Tensor:
    """Indices [U, k, B] of the k smallest of d [U, m, B] (`rank_onehot`'s picks)."""
    m = d.shape[1]
    return (rank_onehot(w, d, k) * w._ranks[:m].view(1, 1, m, 1)).sum(2).long()


def pick(x: torch.Tensor, idx: torch.Tensor, onehot: bool = False) -> torch.Tensor:
    """``x[..., idx[i, b], b]`` for x [..., m, B], idx [n, B] in [0, m): [..., n, B]; ``onehot``: by one-hot weights
    (a compiled step, at most `RANK_PAD` bodies: Inductor fuses it; the gathered numbers for finite x, -0 as +0)."""
    m = x.shape[-2]
    if onehot:
        weights = (idx.unsqueeze(1) == torch.arange(m, device=idx.device).view(m, 1)).to(x.dtype)  # [n, m, B]
        return (x.unsqueeze(-3) * weights).sum(-2)
    lead = x.shape[:-2]
    index = idx.view((1,) * len(lead) + idx.shape).expand(*lead, *idx.shape)
    return torch.gather(x, len(lead), index)
