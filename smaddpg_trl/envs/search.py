"""The world's neighbour search (each UAV's k nearest bodies, contact force, closest gaps): one strategy a world.

``tables``: every UAV–body distance in [U, E, B] tables, built in one pass; ``chunked``: the same tables, bit for bit,
a few UAV rows at a time; ``streamed``: no tables, `envs.streamed`'s compiled kernels work from the positions;
``spatial``: no tables, `envs.spatial.knn` reads Morton-sorted blocks (eager steps only: one host sync a call).
``auto`` takes ``tables`` up to `TABLES_MAX` pair entries U·E·B (past it tables cost more than the arithmetic on
them), else ``streamed``; a compiled step also streams past `RANK_MAX` U³·B, as its rank selection is U·m² a env.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import get_args

from . import spatial
from .config import NeighbourSearch

CHOICES = get_args(NeighbourSearch)
TABLES_MAX = 1 << 21
RANK_MAX = 1 << 22


@dataclass(frozen=True)
class Search:
    """A resolved strategy, read by the world's geometry, contact force and selections."""

    name: str  # tables, chunked, streamed or spatial
    fused: bool = False  # the step runs under `torch.compile`: select by rank, pick by one-hot weights (Inductor fuses)
    chunk: int = spatial.CHUNK  # pair entries of a chunk of UAV rows (chunked; the small tables of streamed, spatial)
    compile_kernels: bool = True  # streamed: its kernels through `torch.compile` (False: eagerly, the tables' floats)
    probe: int = spatial.PROBE  # spatial: blocks a query reads before it falls back to every body

    @property
    def tables(self) -> bool:
        """Whether this strategy keeps all-pairs tables."""
        return self.name in ("tables", "chunked")


def resolve(choice: str, U: int, E: int, B: int, compiled: bool = False) -> Search:
    """The strategy for ``choice`` in a world of U UAVs, E bodies and B envs, its step ``compiled`` or not."""
    if choice not in CHOICES:
        raise ValueError(f"neighbour_search must be one of {list(CHOICES)}, got {choice!r}")
    name = choice
    if choice == "auto":
        name = "streamed" if U * E * B > TABLES_MAX or (compiled and U**3 * B > RANK_MAX) else "tables"
    if name == "spatial" and compiled:
        raise ValueError("neighbour_search='spatial' steps eagerly only; with compile=True choose one of "
                         f"{[c for c in CHOICES if c != 'spatial']}")
    return Search(name, fused=compiled)
