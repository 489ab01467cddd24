"""What a stippling run returns: the final points with their ids (:class:`Result`) and the
per-iteration record of the loop (:class:`History`)."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np


@dataclass
class History:
    """Per-iteration record: points at the start, splits, removals, error, thresholds."""

    points: list = field(default_factory=list)
    splits: list = field(default_factory=list)
    removals: list = field(default_factory=list)
    error: list = field(default_factory=list)
    lower: list = field(default_factory=list)
    upper: list = field(default_factory=list)

    def append(self, points, splits, removals, error, lower, upper):
        self.points.append(int(points))
        self.splits.append(int(splits))
        self.removals.append(int(removals))
        self.error.append(float(error))
        self.lower.append(float(lower))
        self.upper.append(float(upper))

    def __len__(self):
        return len(self.points)

    def as_arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(v) for k, v in dataclasses.asdict(self).items()}


@dataclass
class Result:
    """A finished point set (the points file's fields, docs/formats.md) and how it was reached.

    ``mass_ratio`` is each final cell's mass over its dot's ink.
    """

    xy: np.ndarray
    diameter: np.ndarray
    id: np.ndarray
    width: int
    height: int
    history: History
    mass_ratio: np.ndarray
    next_id: int = 0

    def __len__(self):
        return len(self.xy)

    @classmethod
    def from_points(cls, points: dict, width: int, height: int) -> "Result":
        """The set a points file holds (docs/formats.md fields), to continue an animation from."""
        n = len(points["id"])
        return cls(xy=np.asarray(points["xy"], np.float64), diameter=np.asarray(points["diameter"]),
                   id=np.asarray(points["id"], np.int64), width=width, height=height,
                   history=History(), mass_ratio=np.asarray(points.get("mass_ratio", np.ones(n))),
                   next_id=int(points["next_id"]))

