"""The world's neighbour search: one strategy, chosen when the world is built.

Each step needs, for every UAV, its k nearest UAVs, obstacles and landmarks, its contact force and its closest gaps.
Four strategies compute them (``tests/envs`` pins each to the tables):

- ``tables``: every UAV–body distance in [U, E, B] tables, built in one pass;
- ``chunked``: the same tables built a few UAV rows at a time (at most `CHUNK` entries a chunk), so that a large
  world's temporaries stay small; the same floats as ``tables``, bit for bit;
- ``streamed``: no tables; `envs.streamed`'s fused, compiled kernels compute the selections, the contact force and
  the closest distances straight from the positions;
- ``spatial``: no tables; `envs.spatial.knn` reads Morton-sorted blocks pruned by their bounding boxes (eager steps
  only: its fallback's size is data, one host sync a call).

``auto`` takes ``tables`` up to `TABLES_MAX` pair entries U·E·B and ``streamed`` past it. Past that size the tables
cost more to build, store and re-read than the arithmetic on them. A compiled step also streams from U³·B past
`RANK_MAX`: its tables' rank selection compares every pair of a UAV's bodies (U·m² a env), where the eager
`torch.topk` is ~U·m.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import get_args

from . import spatial
from .config import NeighbourSearch

CHOICES = get_args(NeighbourSearch)
TABLES_MAX = 1 << 21
"""Pair entries U·E·B up to which ``auto`` keeps tables (the trainer's sizes, N <= 24 at B = 1024, N <= 96 at
B = 64)."""
RANK_MAX = 1 << 22
"""U³·B up to which a compiled step keeps tables (``auto``)."""
CHUNK = spatial.CHUNK
"""Pair entries of one chunk of UAV rows: a chunk's temporaries stay a few MB whatever the world's size."""


@dataclass(frozen=True)
class Search:
    """A resolved strategy, read by the world's geometry, contact force and selections."""

    name: str
    """``tables``, ``chunked``, ``streamed`` or ``spatial``."""
    fused: bool = False
    """The env's step runs under `torch.compile`: selections by rank and picks by one-hot weights, pointwise code that
    Inductor fuses into the loops around it (`torch.topk` and gathers stay library calls or scalar loads there)."""
    chunk: int = CHUNK
    """Pair entries of one chunk of UAV rows (``chunked``; the small tables of ``streamed`` and ``spatial``)."""
    compile_kernels: bool = True
    """``streamed``: its kernels run through `torch.compile` (False: the same functions eagerly, the tables' floats)."""
    probe: int = spatial.PROBE
    """``spatial``: blocks a query reads before it falls back to every body."""

    @property
    def tables(self) -> bool:
        """Whether this strategy keeps all-pairs tables."""
        return self.name in ("tables", "chunked")


def resolve(choice: str, U: int, E: int, B: int, compiled: bool = False) -> Search:
    """The strategy for ``choice`` (`WorldConfig.neighbour_search`) in a world of U UAVs, E bodies and B envs whose
    step is ``compiled`` or not."""
    if choice not in CHOICES:
        raise ValueError(f"neighbour_search must be one of {list(CHOICES)}, got {choice!r}")
    name = choice
    if choice == "auto":
        name = "streamed" if U * E * B > TABLES_MAX or (compiled and U**3 * B > RANK_MAX) else "tables"
    if name == "spatial" and compiled:
        raise ValueError("neighbour_search='spatial' steps eagerly only; with compile=True choose one of "
                         f"{[c for c in CHOICES if c != 'spatial']}")
    return Search(name, fused=compiled)


def table_bytes(name: str, U: int, E: int, B: int) -> int:
    """Bytes of the all-pairs tables a world of strategy ``name`` keeps: ``hidden``, ``dist`` and ``gap`` [U, E, B]
    (float32), with ``tables`` also ``rel`` [3, U, E, B]; 0 for ``streamed`` and ``spatial``."""
    per_pair = {"tables": 6, "chunked": 3}.get(name, 0)
    return 4 * per_pair * U * E * B
