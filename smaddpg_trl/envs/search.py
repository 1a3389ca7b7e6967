"""The world's neighbour search (each UAV's k nearest bodies, contact force, closest gaps): one strategy a world.

``tables``: every UAV–body distance in [U, E, B] tables, built in one pass; ``streamed``: no tables, `envs.streamed`'s
compiled kernels work from the positions (the tables' neighbours in their order, the contact force to float rounding
and terms below 1e-8 N). ``auto`` takes ``tables`` up to `TABLES_MAX` pair entries U·E·B (past it tables cost more
than the arithmetic on them), else ``streamed``; a compiled step also streams past `RANK_MAX` U³·B, as its rank
selection is U·m² a env. ``chunked`` and ``spatial`` (``blocks``) are aliases of ``streamed``."""

from __future__ import annotations

from dataclasses import dataclass
from typing import get_args

from .config import NeighbourSearch

CHOICES = get_args(NeighbourSearch)
ALIASES = {"chunked": "streamed", "spatial": "streamed"}
TABLES_MAX = 1 << 21
RANK_MAX = 1 << 22


@dataclass(frozen=True)
class Search:
    """A resolved strategy, read by the world's geometry, contact force and selections."""

    name: str  # tables or streamed
    fused: bool = False  # the step runs under `torch.compile`: select by rank, pick by one-hot weights (Inductor fuses)
    compile_kernels: bool = True  # streamed: its kernels through `torch.compile` (False: eagerly, the tables' floats)

    @property
    def tables(self) -> bool:
        """Whether this strategy keeps all-pairs tables."""
        return self.name == "tables"


def resolve(choice: str, U: int, E: int, B: int, compiled: bool = False) -> Search:
    """The strategy for ``choice`` in a world of U UAVs, E bodies and B envs, its step ``compiled`` or not."""
    if choice not in CHOICES:
        raise ValueError(f"neighbour_search must be one of {list(CHOICES)}, got {choice!r}")
    name = ALIASES.get(choice, choice)
    if name == "auto":
        name = "streamed" if U * E * B > TABLES_MAX or (compiled and U**3 * B > RANK_MAX) else "tables"
    return Search(name, fused=compiled)
