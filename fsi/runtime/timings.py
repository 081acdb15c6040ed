"""Wall-clock time per phase of a run (meshing, assembly, solves, ...)."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class Timings:
    """Wall-clock seconds spent per phase (accumulated)."""

    values: dict[str, float] = field(default_factory=dict)

    def add(self, key: str, seconds: float) -> None:
        self.values[key] = self.values.get(key, 0.0) + seconds
