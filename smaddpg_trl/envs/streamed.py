"""The ``streamed`` neighbour search's kernels: all-pairs results without pair tables, fused and compiled.

Straight from the positions and masks, a few UAV rows at a time: `select`, `closest`, `contact` and `contact_rows`;
`envs.selected` `register`s ``contact_terms`` and ``parts``. A distance is the table's ``norm(p_j − p_i) + hidden``
but for the compiled `sqrt` (correctly rounded; torch's eager CPU one is not): it may be 1 ulp off, and bodies within
one ulp may swap. The kernels compile when the world is built (`selected.warm`); where Inductor fails, `call` runs
them eagerly."""

from __future__ import annotations

import warnings
from functools import cache, reduce

import torch

from .kinematics import norm
from .tables import BIG

CHUNK = 1 << 22  # pair entries of one call's distance block (large: each call has a fixed cost)
LANES = 16  # envs a kernel's vector runs over (`_run`'s layout): a group's bodies contiguous, k passes stay in cache
_BITS = 7  # Morton levels per axis: 128^3 cells over the box

_compiled: dict = {}
_failed: list = []


def _dist(q, qa, p, pa, me):
    """The all-pairs entries ``norm(p_j − q_i) + (1 − pa_j qa_i me_ij) · BIG`` [R, nb, m, L] (`_run`'s layout)."""
    a = pa * qa
    if me is not None:
        a = a * me
    return norm(p - q) + (1.0 - a) * BIG


def _select(q, qa, p, pa, me, k: int):
    """The k nearest [R, nb, k, L] (indices as floats, distances); ``k`` unrolls: one graph per k."""
    d = _dist(q, qa, p, pa, me)
    m = d.shape[2]
    at = torch.arange(m, device=d.device, dtype=d.dtype).view(1, 1, m, 1)  # (float indices: exact below 2^24)
    vals, idx, x = [], [], d
    for _ in range(k):
        v = x.amin(2, keepdim=True)
        i = torch.where(x == v, at, float("inf")).amin(2, keepdim=True)  # the first index holding the minimum
        vals.append(v)
        idx.append(i)
        x = torch.where((d > v) | ((d == v) & (at > i)), d, float("inf"))  # the bodies after it, (distance, index)
    return torch.cat(idx, 2), torch.cat(vals, 2)  # [R, nb, k, L]


def _pushes(r, a, contact_d: float, scale: float, margin: float):
    """Each pair's push [P, 3, ...] from its separation r [P, 3, ...] and visibility a [P, ...] (`tables.push`)."""
    d = norm(r.transpose(0, 1)) + (1.0 - a) * BIG
    return r * (scale * torch.nn.functional.softplus(-(d - contact_d) / margin) / d.clamp_min(1e-6)).unsqueeze(1)


def _contact(q, p, diag, contact_d: float, scale: float, margin: float):
    """Forces [P, 3, t] on row tiles q [P, 4, t, 1] (x, y, z, active) from column tiles p [P, 4, 1, t], and back."""
    t = q.shape[2]
    a = q[:, 3] * p[:, 3] * (1.0 - diag * torch.eye(t, dtype=q.dtype, device=q.device))
    r = p[:, :3] - q[:, :3]  # [P, 3, t, t]
    push = _pushes(r, a, contact_d, scale, margin)
    return -push.sum(3), push.sum(2)


def _contact_rows(pt, qi, bi, contact_d: float, scale: float, margin: float):
    """The contact force [F, 3] on UAV ``qi`` [F] of env ``bi`` [F] from every other UAV of its env (pt [B, 4, U]:
    x, y, z, active; the UAVs innermost, so the loads over them are contiguous)."""
    e = pt[bi]  # [F, 4, U]
    q = pt[bi, :, qi].unsqueeze(2)  # [F, 4, 1]
    U = pt.shape[2]
    others = (torch.arange(U, device=pt.device).view(1, U) != qi.view(-1, 1)).to(pt.dtype)
    return -_pushes(e[:, :3] - q[:, :3], e[:, 3] * q[:, 3] * others, contact_d, scale, margin).sum(2)


def _closest(q, qa, p, pa):
    return _dist(q, qa, p, pa, None).amin(0)  # [nb, m, L]


_KERNELS = {"select": _select, "contact": _contact, "contact_rows": _contact_rows, "closest": _closest}
_DYNAMIC = {"contact": (0, 1, 2), "contact_rows": (1, 2)}  # item counts that are data: these first dims are dynamic


def register(name: str, fn) -> None:
    """Make ``fn`` a kernel `call` runs by ``name`` (`envs.selected`'s contact terms and features)."""
    _KERNELS.setdefault(name, fn)


def call(name: str, *args, compiled: bool = True):
    """Kernel ``name`` on ``args``: compiled, or eagerly where ``compiled`` is off or compiling failed before."""
    if not compiled or _failed:
        return _KERNELS[name](*args)
    if name not in _compiled:
        _compiled[name] = torch.compile(_KERNELS[name], dynamic=None if name in _DYNAMIC else False)
    try:
        # (the env's compiled step may skip guards, `UAVEnv._step`; these kernels see several shapes: guards run)
        for i in _DYNAMIC.get(name, ()):
            torch._dynamo.mark_dynamic(args[i], 0)
        with torch.compiler.set_stance("default"):
            return _compiled[name](*args)
    except Exception as e:  # no C++ compiler, an op Inductor lacks: the same function eagerly, one warning
        _failed.append(e)
        warnings.warn(f"torch.compile of the world's streamed kernels failed ({type(e).__name__}: {str(e)[:200]}); "
                      "running them eagerly (the same results, slower)", stacklevel=3)
        return _KERNELS[name](*args)


def _lanes(x: torch.Tensor, L: int) -> torch.Tensor:
    """[..., n, B] -> [..., B / L, n, L] (B padded with zeros, i.e. hidden envs, to a multiple of L), contiguous."""
    B = x.shape[-1]
    if B % L:
        x = torch.nn.functional.pad(x, (0, L - B % L))
    return x.unflatten(-1, (-1, L)).transpose(-2, -3).contiguous()


def _run(name: str, compiled: bool, q, qa, p, pa, per_row: tuple = (), *const) -> list:
    """``name``'s kernel on `CHUNK`-entry chunks of the query rows q [3, R, B] against bodies p [3, m, B], as queries
    [3, R, nb, 1, L] and bodies [3, 1, nb, m, L] (masks qa, pa alike; ``per_row``: [R, m, 1] or None)."""
    R, m, B = q.shape[1], p.shape[1], q.shape[2]
    # (inference mode whatever the caller's: else each kernel compiles once for the step and once for the reset)
    with torch.inference_mode():
        pl, pal = _lanes(p, LANES).unsqueeze(1), _lanes(pa, LANES).unsqueeze(0)  # [3, 1, nb, m, L], [1, nb, m, L]
        ql, qal = _lanes(q, LANES).transpose(1, 2).unsqueeze(3), _lanes(qa, LANES).transpose(0, 1).unsqueeze(2)
        per_row = [None if x is None else x.clone() for x in per_row]  # ([R, m, 1]: inference tensors too)
        per = max(1, CHUNK // max(m * B, 1))
        out = []
        for i in range(0, R, per):
            r = slice(i, i + per)
            rows = (None if x is None else x[r].view(-1, 1, m, 1) for x in per_row)
            out.append(call(name, ql[:, r], qal[r], pl, pal, *rows, *const, compiled=compiled))
    return out


def _plain(x: torch.Tensor) -> torch.Tensor:
    """``x`` as a normal tensor (the kernels run in inference mode; a caller may write into what it gets)."""
    return x.clone() if x.is_inference() else x


def _unlanes(x: torch.Tensor, B: int) -> torch.Tensor:
    """[..., nb, n, L] -> [..., n, B] (the padding dropped)."""
    return x.transpose(-2, -3).flatten(-2)[..., :B]


def _batches(n: int, per: int, *idx: torch.Tensor, fill: int = 0):
    """(start, real items, index tensors) of calls of at most ``per`` of the n items of ``idx``, one item padded with
    ``fill`` to two (Dynamo specialises a dynamic size of 1)."""
    for i in range(0, n, per):
        m = min(per, n - i)
        yield i, m, [torch.cat([x[i : i + m], x.new_full((1,), fill)]) if m == 1 else x[i : i + m] for x in idx]


@torch.library.custom_op("smaddpg_trl::streamed_select", mutates_args=())
def select(q: torch.Tensor, qa: torch.Tensor, p: torch.Tensor, pa: torch.Tensor, me: torch.Tensor | None,
           k: int, compiled: bool = True) -> tuple[torch.Tensor, torch.Tensor]:
    """Indices (int64) and distances [R, k, B] of the k <= m nearest bodies p [3, m, B] (pa [m, B]) of each query q
    [3, R, B] (qa [R, B]), ties by index, hidden ones (>= BIG) last; ``me`` [R, m, 1] or None: 0 on the query itself."""
    out = _run("select", compiled, q, qa, p, pa, (me,), k)
    idx, d = (torch.cat(x, 0) if len(out) > 1 else x[0] for x in zip(*out))
    B = q.shape[2]
    return _plain(_unlanes(idx, B).long()), _plain(_unlanes(d, B).contiguous())


@torch.library.custom_op("smaddpg_trl::streamed_closest", mutates_args=())
def closest(q: torch.Tensor, qa: torch.Tensor, p: torch.Tensor, pa: torch.Tensor,
            compiled: bool = True) -> torch.Tensor:
    """Distance [m, B] from each body p [3, m, B] (pa [m, B]) to the closest visible query q [3, R, B] (qa [R, B])."""
    out = reduce(torch.minimum, _run("closest", compiled, q, qa, p, pa))
    return _plain(_unlanes(out, q.shape[2]).contiguous())


TILE = 8  # UAVs of a contact tile: one AVX2 vector of columns


@cache
def _spread_table(device) -> torch.Tensor:
    """v -> v's bits spread three apart (bit i to bit 3 i), for v < 2^_BITS: the Morton interleave as a lookup."""
    v = torch.arange(1 << _BITS, dtype=torch.int64)
    return sum(((v >> i) & 1) * (1 << (3 * i)) for i in range(_BITS)).to(device)


def morton(p: torch.Tensor, lo: torch.Tensor, span: torch.Tensor) -> torch.Tensor:
    """Z-order codes [M, B] of positions p [3, M, B] in the box lo + [0, span] (outside points clamp to its faces)."""
    cells = 1 << _BITS
    u = ((p - lo) * (cells / span)).clamp(0, cells - 1).long()
    t = _spread_table(p.device)
    return t[u[0]] + 2 * t[u[1]] + 4 * t[u[2]]


@torch.library.custom_op("smaddpg_trl::streamed_contact", mutates_args=())
def contact(p: torch.Tensor, pa: torch.Tensor, contact_d: float, scale: float, margin: float, reach: float,
            compiled: bool = True) -> torch.Tensor:
    """The soft contact force [3, U, B] on U UAVs (p [3, U, B], pa [U, B]) from every other UAV within ``reach``
    margins of contact (`tables.push`'s terms), for a world too crowded for its selection. Each env's UAVs are
    Morton-sorted into tiles of `TILE`; only tile pairs whose boxes come that near are computed (a pair left out pushes
    below scale · softplus(−reach)), each once, batched over every env (their count is data: one host sync)."""
    U, B, dev = p.shape[1], p.shape[2], p.device
    t, T = TILE, -(-U // TILE)
    with torch.inference_mode():  # (as `_run`)
        on = pa > 0.5
        inf = torch.tensor(float("inf"), device=dev, dtype=p.dtype)
        lo = torch.where(on, p, inf).amin(1, keepdim=True)  # [3, 1, B]: the env's UAVs' box
        span = (torch.where(on, p, -inf).amax(1, keepdim=True) - lo).clamp_min(1e-3)  # (no active UAVs: 1e-3)
        lo = torch.where(lo.isfinite(), lo, 0.0)  # (an env without active UAVs: any box)
        # (21-bit codes, inactive UAVs last: int32, each env's row contiguous for the sort, hence the copy)
        code = torch.where(on.T, morton(p, lo, span).T.int(), 1 << 30).contiguous()
        order = torch.cat([code.argsort(1).T, torch.full((T * t - U, B), U, device=dev, dtype=torch.long)], 0)
        p_ext = torch.cat([p, p.new_zeros(3, 1, B)], 1)
        ps = torch.gather(p_ext, 1, order.unsqueeze(0).expand(3, -1, -1)).view(3, T, t, B)
        pas = torch.gather(torch.cat([pa, pa.new_zeros(1, B)], 0), 0, order).view(T, t, B)
        # tile boxes over active UAVs (empty: never near); a box gap <= every pair's float distance across them
        member = pas.unsqueeze(0) > 0.5
        box_lo, box_hi = torch.where(member, ps, inf).amin(2), torch.where(member, ps, -inf).amax(2)  # [3, T, B]
        gap = torch.maximum(box_lo.unsqueeze(2) - box_hi.unsqueeze(1), box_lo.unsqueeze(1) - box_hi.unsqueeze(2))
        near = norm(gap.clamp_min(0)) < contact_d + reach * margin  # [T, T, B] (NaN between empty tiles: False)
        near &= torch.ones(T, T, dtype=torch.bool, device=dev).triu().unsqueeze(-1)  # each tile pair once
        ta, tb, env = near.nonzero(as_tuple=True)
        # tiles as rows [T B + 1, 4, t]: x, y, z, active (row T B: an empty tile, the padding of the last call)
        tiles = torch.cat([torch.cat([ps, pas.unsqueeze(0)], 0).permute(1, 3, 0, 2).reshape(T * B, 4, t),
                           p.new_zeros(1, 4, t)], 0)
        ra, rb = ta * B + env, tb * B + env
        force = p.new_zeros(T * B + 1, 3, t)
        for _, _, (a_i, b_i) in _batches(len(ra), max(1, CHUNK // (t * t)), ra, rb, fill=T * B):
            diag = a_i == b_i  # (the padding: the empty tile against itself)
            f_rows, f_cols = call("contact", tiles[a_i].unsqueeze(3), tiles[b_i].unsqueeze(2),
                                  diag.to(p.dtype).view(-1, 1, 1), contact_d, scale, margin, compiled=compiled)
            force.index_add_(0, a_i, f_rows)
            force.index_add_(0, torch.where(diag, T * B, b_i), f_cols)  # (a tile with itself: its rows hold all)
        fs = force[: T * B].view(T, B, 3, t).permute(2, 0, 3, 1).reshape(3, T * t, B)
        out = p_ext.new_zeros(3, U + 1, B).scatter_(1, order.unsqueeze(0).expand(3, -1, -1), fs)
    return _plain(out[:, :U].contiguous())


def contact_rows(p: torch.Tensor, pa: torch.Tensor, qi: torch.Tensor, bi: torch.Tensor, contact_d: float,
                 scale: float, margin: float, compiled: bool = True) -> torch.Tensor:
    """`contact`'s force [3, F] for a few crowded UAVs ``qi`` of envs ``bi`` [F], from every other UAV of the env."""
    U, F = p.shape[1], len(qi)
    with torch.inference_mode():  # (as `_run`)
        pt = torch.cat([p, pa.unsqueeze(0)], 0).permute(2, 0, 1).contiguous()  # [B, 4, U]
        # (inference tensors, as the padding `_batches` adds: one dispatch key set, so one compiled graph)
        qi, bi = qi.clone(), bi.clone()
        out = p.new_empty(F, 3)
        for i, m, (q_i, b_i) in _batches(F, max(1, CHUNK // max(U, 1)), qi, bi):
            out[i : i + m] = call("contact_rows", pt, q_i, b_i, contact_d, scale, margin, compiled=compiled)[:m]
    return _plain(out.T.contiguous())


# Opaque to an enclosing `torch.compile` (the env's step): one node each, of these shapes, called at run time.
@select.register_fake
def _(q, qa, p, pa, me, k, compiled=True):
    R, B = q.shape[1], q.shape[2]
    return q.new_empty((R, k, B), dtype=torch.long), q.new_empty((R, k, B))


@closest.register_fake
def _(q, qa, p, pa, compiled=True):
    return p.new_empty(p.shape[1:])


@contact.register_fake
def _(p, pa, contact_d, scale, margin, reach, compiled=True):
    return p.new_empty(p.shape)
