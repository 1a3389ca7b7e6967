"""Large worlds without pair tables: the all-pairs selections and closest distances in fused, compiled kernels.

Past `world.ONE_PASS` entries the world's [U, E, B] pair tables (136M entries a step at N = 256, B = 1024) cost more
to build, store and re-read than the arithmetic on them: eager, each entry is written and read by ~30 separate ops.
Here the results a step needs from the pairs are computed straight from the positions and masks, a few UAV rows at a
time, by kernels `torch.compile` (Inductor) fuses — each call's distances built once into a cache-sized block and
reduced there:

- `select`: the k nearest bodies of a block for each UAV, nearest first, ties by index (`World._topk_select`'s
  order), as k passes of a masked minimum (the value, then the first index holding it);
- `closest`: each body's distance to its closest visible UAV (`World.closest_uav`);
- `contact`: the soft contact force summed over every pair of UAVs (each pair once), for a crowded world.

The world takes its contact force from the selected UAVs (`world.CONTACT_K`), or from `contact` when too many UAVs
are crowded for that (`world.CROWDED`). Each distance is the table's entry
``norm(p_j − p_i) + hidden`` with one difference: the compiled `sqrt` is IEEE's correctly rounded one, while this
torch's eager CPU `sqrt` is off by one ulp on ~15% of inputs (measured: `torch.sqrt` against NumPy on 1M floats), so
a distance here can be 1 ulp from the table's and two bodies within one ulp of each other may swap
(``tests/envs/test_streamed.py`` pins the rest to the tables, and everything bit for bit with the kernels eager).

`select`, `closest` and `contact` are custom ops (``torch.library``): the env's compiled step
(`make_env(..., compile=True)`, the trainer's long runs) traces each as one node and calls it at run time, so a
compiled large world keeps no tables either and fuses everything around them (N = 256, B = 1024: ~6 s to the first
steps with a warm Inductor cache, ~45-55 s cold, where tracing the chunked tables had not finished in 12 minutes).

Hand-written: TorchRL and VMAS build all-pairs tensors (VMAS's collisions too); `torch.cdist` + `topk` is that form.
Without a C++ compiler (or where Inductor fails) the same functions run eagerly, with one warning: the same results,
more slowly. Compiling costs seconds once per shape a process sees (Inductor's disk cache makes it ~1 s after).
"""

from __future__ import annotations

import warnings

import torch

from .kinematics import norm

BIG = 1e9
"""Distance of an invisible pair (`world.BIG`)."""
CHUNK = 1 << 22
"""Pair entries of one call's distance block (16 MB). Measured at N = 256, B = 1024: 1, 4, 8 and 16 UAV rows a call
(2^18 ... 2^22 entries) took 413, 318, 281 and 263 ms for the 3-pass selection — each call has a fixed cost."""
LANES = 16
"""Envs a kernel's vector runs over (`_dist`'s layout): with the envs innermost and a group's bodies contiguous, the
k passes over one group's m distances stay in L1 (batch-last [rows, m, B] blocks read them 4 KB apart: at N = 256,
B = 1024 the 8-pass selection took 480-630 ms against 345-350 with lanes of 16; lanes of 8 or 32 were slower)."""
COMPILE = True
"""Run the kernels compiled (tests of the logic set it False: the same functions, eagerly)."""

_compiled: dict = {}
_failed: list = []


def _dist(q, qa, p, pa, me):
    """The all-pairs entries from queries q [3, R, nb, 1, L] (active qa [R, nb, 1, L]) to bodies p [3, 1, nb, m, L] (pa
    [1, nb, m, L]): ``norm(p_j − q_i) + (1 − pa_j qa_i me_ij) · BIG`` [R, nb, m, L] (``me`` [R, 1, m, 1]: 0 on a body
    itself, or None) — the envs cut into nb groups of `LANES`, the bodies of a group contiguous."""
    a = pa * qa
    if me is not None:
        a = a * me
    return norm(p - q) + (1.0 - a) * BIG


def _select(q, qa, p, pa, me, k: int):
    d = _dist(q, qa, p, pa, me)
    m = d.shape[2]
    at = torch.arange(m, device=d.device, dtype=d.dtype).view(1, 1, m, 1)  # (float indices: exact below 2^24)
    vals, idx = [], []
    x = d
    for _ in range(k):
        v = x.amin(2, keepdim=True)
        i = torch.where(x == v, at, float("inf")).amin(2, keepdim=True)  # the first index holding the minimum
        vals.append(v)
        idx.append(i)
        x = torch.where((d > v) | ((d == v) & (at > i)), d, float("inf"))  # the bodies after it, (distance, index)
    return torch.cat(idx, 2), torch.cat(vals, 2)  # [R, nb, k, L]


def _contact(q, qa, p, pa, me, contact_d: float, scale: float, margin: float):
    d = _dist(q, qa, p, pa, me)  # [t, nb, t, L]: a tile of row UAVs against a tile of column UAVs
    push = (p - q) * (scale * torch.nn.functional.softplus(-(d - contact_d) / margin) / d.clamp_min(1e-6))
    return -push.sum(3), push.sum(1)  # the rows' force [3, t, nb, L], the columns' (equal and opposite) [3, nb, t, L]


def _closest(q, qa, p, pa):
    return _dist(q, qa, p, pa, None).amin(0)  # [nb, m, L]


_KERNELS = {"select": _select, "contact": _contact, "closest": _closest}


def _kernel(name: str):
    if not COMPILE or _failed:
        return _KERNELS[name]
    if name not in _compiled:
        _compiled[name] = torch.compile(_KERNELS[name], dynamic=False)
    return _compiled[name]


def _call(name: str, *args, **kw):
    try:
        # (the env's compiled step may run with guard evaluation skipped, `UAVEnv._step`; these kernels see several
        # shapes — a world's last row chunk — so their guards always run)
        with torch.compiler.set_stance("default"):
            return _kernel(name)(*args, **kw)
    except Exception as e:  # no C++ compiler, an op Inductor lacks: the same function eagerly, one warning
        if not COMPILE or _failed:
            raise
        _failed.append(e)
        warnings.warn(f"torch.compile of the world's streamed kernels failed ({type(e).__name__}: {str(e)[:200]}); "
                      "running them eagerly (the same results, slower)", stacklevel=3)
        return _KERNELS[name](*args, **kw)


def _lanes(x: torch.Tensor, L: int) -> torch.Tensor:
    """[..., n, B] -> [..., B / L, n, L] (B padded with zeros, i.e. hidden envs, to a multiple of L), contiguous."""
    B = x.shape[-1]
    if B % L:
        x = torch.nn.functional.pad(x, (0, L - B % L))
    return x.unflatten(-1, (-1, L)).transpose(-2, -3).contiguous()


def _run(name: str, q, qa, p, pa, per_row: tuple = (), *const) -> list:
    """``name``'s kernel on chunks of the queries' rows (at most `CHUNK` pair entries each), in the lane layout
    (`_dist`): the results, in row order. ``per_row``: [R, m, 1] tensors (or None) cut by rows."""
    R, m, B = q.shape[1], p.shape[1], q.shape[2]
    # (inference mode whatever the caller's: the env's compiled step calls these ops in it, its reset does not, and the
    # kernels' guards tell the two apart — each kernel would be compiled twice, and Dynamo keeps 8 graphs a function)
    with torch.inference_mode():
        pl, pal = _lanes(p, LANES).unsqueeze(1), _lanes(pa, LANES).unsqueeze(0)  # [3, 1, nb, m, L], [1, nb, m, L]
        ql, qal = _lanes(q, LANES).transpose(1, 2).unsqueeze(3), _lanes(qa, LANES).transpose(0, 1).unsqueeze(2)
        per_row = [None if x is None else x.clone() for x in per_row]  # ([R, m, 1]: inference tensors too)
        per = max(1, CHUNK // max(m * B, 1))
        out = []
        for i in range(0, R, per):
            r = slice(i, min(i + per, R))
            rows = (None if x is None else x[r].view(-1, 1, m, 1) for x in per_row)
            out.append(_call(name, ql[:, r], qal[r], pl, pal, *rows, *const))
    return out


def _plain(x: torch.Tensor) -> torch.Tensor:
    """``x`` as a normal tensor (`_run` computes in inference mode; a caller may write into what it gets)."""
    return x.clone() if x.is_inference() else x


def _unlanes(x: torch.Tensor, B: int) -> torch.Tensor:
    """[..., nb, n, L] -> [..., n, B] (the padding dropped)."""
    return x.transpose(-2, -3).flatten(-2)[..., :B]


@torch.library.custom_op("smaddpg_trl::streamed_select", mutates_args=())
def select(q: torch.Tensor, qa: torch.Tensor, p: torch.Tensor, pa: torch.Tensor, me: torch.Tensor | None,
           k: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Indices (int64) and distances [R, k, B] of the k nearest bodies p [3, m, B] (pa [m, B]) of each query q
    [3, R, B] (qa [R, B]), nearest first, ties by index; hidden ones (>= BIG) last. ``me`` [R, m, 1] or None: 0 where
    the query is the body itself. Needs k <= m."""
    out = _run("select", q, qa, p, pa, (me,), k)
    idx, d = (torch.cat(x, 0) if len(out) > 1 else x[0] for x in zip(*out))
    B = q.shape[2]
    return _plain(_unlanes(idx, B).long()), _plain(_unlanes(d, B).contiguous())


@torch.library.custom_op("smaddpg_trl::streamed_closest", mutates_args=())
def closest(q: torch.Tensor, qa: torch.Tensor, p: torch.Tensor, pa: torch.Tensor) -> torch.Tensor:
    """Distance [m, B] from each body p [3, m, B] (pa [m, B]) to the closest visible query q [3, R, B] (qa [R, B]):
    the all-pairs table's ``amin(0)``, BIG or more if none."""
    out = None
    for d in _run("closest", q, qa, p, pa):
        out = d if out is None else torch.minimum(out, d)
    return _plain(_unlanes(out, q.shape[2]).contiguous())


@torch.library.custom_op("smaddpg_trl::streamed_contact", mutates_args=())
def contact(p: torch.Tensor, pa: torch.Tensor, contact_d: float, scale: float, margin: float) -> torch.Tensor:
    """The soft contact force [3, U, B] on U UAVs (p [3, U, B], pa [U, B]) from every other UAV, ``−Σ_j rel_ij ·
    scale · softplus(−gap_ij / margin) / max(d_ij, 1e-6)`` (gap = d − contact_d): `World.contact_force`'s all-pairs sum
    over the UAVs, for a world too crowded for its selection's fallback. A pair's push is equal and
    opposite, so the UAVs are cut into T tiles of t (padded with hidden UAVs) and each pair of tiles is computed once:
    T (T + 1) / 2 tile pairs of t² entries, ~60% of the U² pairs at U = 257 (the transcendentals are the cost)."""
    U, B = p.shape[1], p.shape[2]
    t_max = max(1, int((CHUNK / max(B, 1)) ** 0.5))  # tiles of t² B <= CHUNK entries
    T = -(-U // t_max)
    t = -(-U // T)
    with torch.inference_mode():  # (as `_run`)
        pad = T * t - U
        pl = _lanes(torch.nn.functional.pad(p, (0, 0, 0, pad)), LANES)  # [3, nb, T t, L]
        pal = _lanes(torch.nn.functional.pad(pa, (0, 0, 0, pad)), LANES)  # [nb, T t, L]
        rows, ra = pl.transpose(1, 2).unsqueeze(3), pal.transpose(0, 1).unsqueeze(2)  # [3, T t, nb, 1, L]
        cols, ca = pl.unsqueeze(1), pal.unsqueeze(0)  # [3, 1, nb, T t, L]
        diag = (1.0 - torch.eye(t, dtype=p.dtype, device=p.device)).view(t, 1, t, 1)  # a UAV does not push itself
        one = torch.ones_like(diag)
        force = torch.zeros(3, T * t, pl.shape[1], LANES, dtype=p.dtype, device=p.device)
        for a in range(T):
            ta = slice(a * t, (a + 1) * t)
            for b in range(a, T):
                tb = slice(b * t, (b + 1) * t)
                f_rows, f_cols = _call("contact", rows[:, ta], ra[ta], cols[:, :, :, tb], ca[:, :, tb],
                                       diag if a == b else one, contact_d, scale, margin)
                force[:, ta] += f_rows
                if a != b:
                    force[:, tb] += f_cols.transpose(1, 2)
    return _plain(force.flatten(-2)[:, :U, :B].contiguous())


# Opaque to an enclosing `torch.compile` (the env's whole step, `make_env(..., compile=True)`): Dynamo traces these
# ops as one node each (their shapes below) and calls them at run time, so a compiled step of a large world keeps no
# pair tables either, and fuses everything around them.
@select.register_fake
def _(q, qa, p, pa, me, k):
    R, B = q.shape[1], q.shape[2]
    return q.new_empty((R, k, B), dtype=torch.long), q.new_empty((R, k, B))


@closest.register_fake
def _(q, qa, p, pa):
    return p.new_empty(p.shape[1:])


@contact.register_fake
def _(p, pa, contact_d, scale, margin):
    return p.new_empty(p.shape)
