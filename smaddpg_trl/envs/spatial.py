"""Exact k-nearest-neighbour search for large worlds: Morton-sorted blocks with bounding boxes, pruned by a lower bound.

Each env's bodies are sorted along a Morton (Z-order) curve of the arena and cut into blocks of `BLOCK`; a query
reads only the `PROBE` blocks whose boxes are nearest: U x (M / BLOCK) bounds and U x PROBE x BLOCK distances
instead of U x M. Exact: the bodies, their order (distance, then index) and distances are the all-pairs result bit
for bit (the same float operations; IEEE rounding being monotone, a box's bound never exceeds the float distance of
a body in it). A query whose k-th candidate is not strictly closer than the next unread box's bound is recomputed
against every body; that fallback's size is data (one host sync a call), so this search is opt-in for eager steps,
never ``auto``'s. No library here does batched per-env exact kNN with index tie-breaking on CPU and CUDA.
"""

from __future__ import annotations

from functools import cache

import torch

from .kinematics import norm

BIG = 1e9  # distance of an invisible pair, in every world module (finite, so float masks never meet inf · 0)
CHUNK = 1 << 20  # elements of a temporary pair table, here and in the world's chunked tables (`Search.chunk`)
BLOCK, PROBE = 4, 16  # bodies per block, blocks read per query: 64 candidates for a query's k nearest
_BITS = 7  # Morton levels per axis: 128^3 cells over the arena


@cache
def _spread_table(device) -> torch.Tensor:
    """v -> v's bits spread three apart (bit i to bit 3 i), for v < 2^_BITS: the Morton interleave as a lookup."""
    v = torch.arange(1 << _BITS, dtype=torch.int64)
    out = torch.zeros_like(v)
    for i in range(_BITS):
        out += ((v >> i) & 1) * (1 << (3 * i))
    return out.to(device)


def morton(p: torch.Tensor, lo: torch.Tensor, span: torch.Tensor) -> torch.Tensor:
    """Z-order codes [M, B] of positions p [3, M, B] in the box lo + [0, span] (outside points clamp to its faces)."""
    cells = 1 << _BITS
    u = ((p - lo) * (cells / span)).clamp(0, cells - 1).long()
    t = _spread_table(p.device)
    return t[u[0]] + 2 * t[u[1]] + 4 * t[u[2]]


def sort_keys(d: torch.Tensor, idx: torch.Tensor, m: int) -> torch.Tensor:
    """int64 keys ordering distances d >= 0 of m bodies, ties by index ``idx``: the float's bits, then the index."""
    shift = max(m - 1, 1).bit_length()
    # (x · 2^shift + index: a shift and an or, bit for bit; torch's CPU int64 multiply beats `<<`)
    return d.view(torch.int32).to(torch.int64) * (1 << shift) + idx


def knn(q: torch.Tensor, p: torch.Tensor, visible: torch.Tensor, q_active: torch.Tensor, k: int, *,
        lo: torch.Tensor, span: torch.Tensor, same: bool = False, block: int = BLOCK,
        probe: int = PROBE) -> tuple[torch.Tensor, torch.Tensor]:
    """Indices into p and distances [Q, k, B] of the k <= M nearest visible bodies of p [3, M, B] (``visible`` [M, B])
    of every query q [3, Q, B], ties by index, missing ones (or an inactive query, ``q_active`` [Q, B]) >= BIG.
    ``same``: q is p[:, :Q] (a body does not see itself). ``lo``/``span`` [3, 1, 1]: the Morton codes' box."""
    M, B = p.shape[1], p.shape[2]
    Q, dev = q.shape[1], p.device
    nb = -(-M // block)
    T = min(max(probe, -(-k // block)), nb)  # at least k candidates
    # sort each env's bodies along the Z curve (invisible ones last) and cut the order into blocks; slot M: no body
    code = torch.where(visible, morton(p, lo, span), torch.full((), 1 << 62, device=dev, dtype=torch.int64))
    order = code.argsort(0)
    order = torch.cat([order, order.new_full((nb * block - M, B), M)], 0)  # [nb·block, B]
    p_ext = torch.cat([p, p.new_zeros(3, 1, B)], 1)
    vis_ext = torch.cat([visible, visible.new_zeros(1, B)], 0)
    ps = torch.gather(p_ext, 1, order.unsqueeze(0).expand(3, -1, -1)).view(3, nb, block, B)
    vs = torch.gather(vis_ext, 0, order).view(1, nb, block, B)
    inf = torch.tensor(float("inf"), device=dev)
    box_lo = torch.where(vs, ps, inf).amin(2)  # [3, nb, B]; an empty block: +inf (its bound is +inf)
    box_hi = torch.where(vs, ps, -inf).amax(2)
    # the queries in chunks whose [3, rows, blocks, B] temporaries stay within `CHUNK`
    rows = max(1, CHUNK // (3 * max(nb, T * block) * B))
    out = []
    for r0 in range(0, Q, rows):
        r = slice(r0, min(r0 + rows, Q))
        out.append(_probe(q[:, r], q_active[r], p_ext, vis_ext, order, box_lo, box_hi, k, M, T, block, same, r0))
    idx, d, ok = (torch.cat(x, 0) if len(x) > 1 else x[0] for x in zip(*out))
    bad = (~ok).nonzero()  # [F, 2] (query, env): the fallback, against every body
    per = max(1, CHUNK // (3 * (M + 1)))
    for f0 in range(0, len(bad), per):
        qi, bi = bad[f0 : f0 + per, 0], bad[f0 : f0 + per, 1]
        ci_all = torch.arange(M, device=dev).view(M, 1).expand(M, len(qi))
        # one "env" per failing query: the same `_select` on [3, 1, M, F]-shaped inputs
        qf = q[:, qi, bi].unsqueeze(1)  # [3, 1, F]
        pf = torch.cat([p[:, :, bi], p.new_zeros(3, 1, len(qi))], 1)  # [3, M + 1, F]
        vf = torch.cat([visible[:, bi], visible.new_zeros(1, len(qi))], 0)
        idx_f, d_f = _select(qf, pf, vf, q_active[qi, bi].unsqueeze(0), ci_all.unsqueeze(0), k, M, same, rows=qi)
        idx[qi, :, bi], d[qi, :, bi] = idx_f[0].T, d_f[0].T
    return idx.clamp_max(M - 1), d  # (a missing neighbour may be the padding slot M: any body will do, d >= BIG)


def _probe(q, q_active, p_ext, vis_ext, order, box_lo, box_hi, k, M, T, block, same, r0):
    """`knn` for queries q [3, Q, B] (rows r0 ...): the k nearest in the T nearest blocks, and whether that is exact."""
    Q, B, dev = q.shape[1], q.shape[2], q.device
    nb = box_lo.shape[1]
    qe = q.unsqueeze(2)  # [3, Q, 1, B]
    # per axis the distance to the box (one of the two differences is positive, or neither): [3, Q, nb, B]
    gap = torch.maximum(box_lo.unsqueeze(1) - qe, qe - box_hi.unsqueeze(1)).clamp_min(0)
    bound = norm(gap)  # [Q, nb, B]: <= the float distance of every body in the block
    if T < nb:  # (topk along the last, contiguous dim: far faster than along a middle dim)
        near = bound.transpose(1, 2).contiguous().topk(T + 1, dim=-1, largest=False, sorted=True)
        blocks, next_bound = near.indices[..., :T].transpose(1, 2), near.values[..., T]
    else:
        blocks = torch.arange(nb, device=dev).view(1, nb, 1).expand(Q, nb, B)
        next_bound = torch.full((Q, B), float("inf"), device=dev)
    slot = (blocks.unsqueeze(2) * block + torch.arange(block, device=dev).view(1, 1, block, 1)).flatten(1, 2)
    ci = torch.gather(order.unsqueeze(0).expand(Q, -1, -1), 1, slot)  # [Q, C, B] body indices (M: none)
    idx, d = _select(q, p_ext, vis_ext, q_active, ci, k, M, same, first_row=r0)
    return idx, d, (d[:, -1] < next_bound) | ~q_active  # nothing unread as close as the k-th (strictly: ties by index)


def _select(q, p_ext, vis_ext, q_active, ci, k, M, same, rows=None, first_row=0):
    """The k nearest of the candidates ci [Q, C, B] (indices into p_ext [3, M + 1, B], M: none) of each query (query
    i is body ``first_row + i``, or ``rows`` [B] when each "env" is one query: the fallback)."""
    Q = q.shape[1]
    vis = torch.gather(vis_ext.unsqueeze(0).expand(Q, -1, -1), 1, ci) & q_active.unsqueeze(1)
    if same:  # a body does not see itself
        me = torch.arange(Q, device=q.device).view(Q, 1, 1) + first_row if rows is None else rows.view(1, 1, -1)
        vis = vis & (ci != me)
    cp = torch.gather(p_ext.unsqueeze(1).expand(-1, Q, -1, -1), 2, ci.unsqueeze(0).expand(3, -1, -1, -1))
    # the all-pairs entry: norm(p_j − q_i) + hidden (0 for a visible pair, BIG otherwise)
    d = norm(cp - q.unsqueeze(2)) + (~vis).to(q.dtype) * BIG  # [Q, C, B]
    key = sort_keys(d, ci, M).transpose(1, 2).contiguous()  # [Q, B, C]: topk along the contiguous dim
    pos = key.topk(k, dim=-1, largest=False, sorted=True).indices.transpose(1, 2)
    return torch.gather(ci, 1, pos), torch.gather(d, 1, pos)
