"""Large worlds without pair tables: the all-pairs selections, contact force and closest distances in fused kernels.

Past `world.ONE_PASS` elements the world's [U, E, B] pair tables (136M entries a step at N = 256, B = 1024) cost
more to build, store and re-read than the arithmetic on them: eager, each entry is written and read by ~30 separate
ops (README "World speed", session 26). Here every result a step needs from the pairs is computed straight from the
positions and masks, a few UAV rows at a time, by kernels `torch.compile` (Inductor) fuses — a block's distances
are built once per call into a cache-sized buffer and reduced in place:

- `select`: the k nearest bodies of a block for each UAV, nearest first, ties by index (`World._topk_select`'s
  order), as k passes of a masked minimum (the value, then the first index holding it);
- `contact`: the soft contact force summed over every UAV and obstacle (`World.contact_force`'s all-pairs sum);
- `closest`: each body's distance to its closest visible UAV (`World.closest_uav`).

Each distance is `norm(p_j − p_i) + hidden`, the all-pairs table's entry, with one difference: the compiled `sqrt` is
IEEE's correctly rounded one, while this torch's eager CPU `sqrt` is off by one ulp on ~15% of inputs (measured:
`torch.sqrt` against NumPy on 1M floats), so a distance here can be 1 ulp from the table's, and two bodies whose
distances are within one ulp may swap (``tests/envs/test_streamed.py`` pins everything else to the tables).

Hand-written: TorchRL and VMAS build all-pairs tensors (VMAS's collisions too); `torch.cdist` + `topk` is that
form. Without a C++ compiler (or where Inductor fails) the same functions run eagerly, with one warning: the same
results, more slowly. Compiling costs ~10–40 s once per shape a process sees (Inductor's cache makes it ~1 s after).
"""

from __future__ import annotations

import warnings

import torch

from .kinematics import norm

BIG = 1e9
"""Distance of an invisible pair (`world.BIG`)."""
CHUNK = 1 << 21
"""Pair entries of one call's [rows, m, B] distance block (8 MB; measured at N = 256, B = 1024: blocks of 2^18
entries, or tiles of 64 or 256 envs, made the step 1.1-1.3x slower — more calls for the same arithmetic)."""
COMPILE = True
"""Run the kernels compiled (tests of the logic set it False: the same functions, eagerly)."""

_compiled: dict = {}
_failed: list = []


def _dist(q, qa, p, pa, me):
    """The all-pairs entries from queries q [3, R, B] (active qa [R, B]) to bodies p [3, m, B] (pa [m, B]):
    ``norm(p_j − q_i) + (1 − pa_j qa_i me_ij) · BIG`` [R, m, B] (``me`` [R, m, 1]: 0 on a body itself, or None), and
    the vectors [3, R, m, B]."""
    rel = p.unsqueeze(1) - q.unsqueeze(2)
    a = pa.unsqueeze(0) * qa.unsqueeze(1)
    if me is not None:
        a = a * me
    return norm(rel) + (1.0 - a) * BIG, rel


def _select(q, qa, p, pa, me, k: int):
    d = _dist(q, qa, p, pa, me)[0]
    m = d.shape[1]
    at = torch.arange(m, device=d.device, dtype=d.dtype).view(1, m, 1)  # (float indices: exact below 2^24)
    vals, idx = [], []
    x = d
    for j in range(k):
        if j:  # the bodies after the last one taken, in (distance, index) order
            x = torch.where((d > v) | ((d == v) & (at > i)), d, float("inf"))
        v = x.amin(1, keepdim=True)
        i = torch.where(x == v, at, float("inf")).amin(1, keepdim=True)  # the first index holding the minimum
        vals.append(v)
        idx.append(i)
    return torch.cat(idx, 1), torch.cat(vals, 1)


def _contact(q, qa, p, pa, me, contact_d, scale: float, margin: float):
    d, rel = _dist(q, qa, p, pa, me)
    mag = scale * torch.nn.functional.softplus(-(d - contact_d) / margin)
    return -(rel * (mag / d.clamp_min(1e-6))).sum(2)


def _closest(q, qa, p, pa):
    return _dist(q, qa, p, pa, None)[0].amin(0)


_KERNELS = {"select": _select, "contact": _contact, "closest": _closest}


def _kernel(name: str):
    if not COMPILE or _failed:
        return _KERNELS[name]
    if name not in _compiled:
        _compiled[name] = torch.compile(_KERNELS[name], dynamic=False)
    return _compiled[name]


def _call(name: str, *args, **kw):
    try:
        return _kernel(name)(*args, **kw)
    except Exception as e:  # no C++ compiler, an op Inductor lacks: the same function eagerly, one warning
        if not COMPILE or _failed:
            raise
        _failed.append(e)
        warnings.warn(f"torch.compile of the world's streamed kernels failed ({type(e).__name__}: {str(e)[:200]}); "
                      "running them eagerly (the same results, slower)", stacklevel=3)
        return _KERNELS[name](*args, **kw)


def _run(name: str, q, qa, p, pa, per_row: tuple, *const) -> list:
    """``name``'s kernel on chunks of the queries' rows (at most `CHUNK` pair entries each): [(rows, result)]; the
    ``per_row`` tensors [R, m, 1] (or None) are cut by rows."""
    per = max(1, CHUNK // max(p.shape[1] * q.shape[2], 1))
    out = []
    for i in range(0, q.shape[1], per):
        r = slice(i, min(i + per, q.shape[1]))
        out.append((r, _call(name, q[:, r], qa[r], p, pa, *(None if x is None else x[r] for x in per_row), *const)))
    return out


def select(q, qa, p, pa, me, k: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Indices (int64) and distances [R, k, B] of the k nearest bodies p [3, m, B] (pa [m, B]) of each query q
    [3, R, B] (qa [R, B]), nearest first, ties by index; hidden ones (>= BIG) last. ``me`` [R, m, 1] or None: 0 where
    the query is the body itself. Needs k <= m."""
    out = _run("select", q, qa, p, pa, (me,), k)
    idx, d = (torch.cat(x, 0) if len(out) > 1 else x[0] for x in zip(*(o for _, o in out)))
    return idx.long(), d


def contact(q, qa, p, pa, me, contact_d, scale: float, margin: float) -> torch.Tensor:
    """``−Σ_j rel_ij · scale · softplus(−gap_ij / margin) / max(d_ij, 1e-6)`` [3, R, B] over the bodies p [3, m, B]
    (``contact_d`` [R, m, 1]: the pairs' contact distances; gap = d − contact_d)."""
    out = [f for _, f in _run("contact", q, qa, p, pa, (me, contact_d), scale, margin)]
    return torch.cat(out, 1) if len(out) > 1 else out[0]


def closest(q, qa, p, pa) -> torch.Tensor:
    """Distance [m, B] from each body p [3, m, B] (pa [m, B]) to the closest visible query q [3, R, B] (qa [R, B]):
    the all-pairs table's ``amin(0)``, BIG or more if none."""
    out = None
    for _, d in _run("closest", q, qa, p, pa, ()):
        out = d if out is None else torch.minimum(out, d)
    return out
