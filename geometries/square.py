"""Square: a rectangle of aspect ratio 1 (the aspect_ratio key must be 1)."""

from dataclasses import dataclass

from geometries.rectangle import Rectangle


@dataclass(frozen=True)
class Square(Rectangle):
    name = "square"

    def __post_init__(self) -> None:
        if self.aspect_ratio != 1.0:
            raise ValueError("a square has aspect_ratio 1")
