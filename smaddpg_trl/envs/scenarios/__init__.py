from .base import Group, Scenario
from .communication import Communication
from .deception import Deception
from .planning import Planning

SCENARIOS: dict[str, type[Scenario]] = {s.name: s for s in (Planning, Deception, Communication)}

__all__ = ["SCENARIOS", "Group", "Scenario", "Planning", "Deception", "Communication"]
