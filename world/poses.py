"""Where the robots stand: one robot's pose, and every robot's at one moment as the arena read
them in one go (the log and the dashboards take them rounded, every iteration)."""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass

#: Poses go to the logs (and to dashboards) with this many decimals: 0.1 mm and 0.1 mrad.
POSE_DECIMALS = 4

Rounded = tuple[float, float, float]


@dataclass(frozen=True)
class Pose:
    x_m: float
    y_m: float
    heading_rad: float

    def rounded(self) -> Rounded:
        """As logs and dashboards are sent it."""
        return (
            round(self.x_m, POSE_DECIMALS),
            round(self.y_m, POSE_DECIMALS),
            round(self.heading_rad, POSE_DECIMALS),
        )


class PoseTable(Mapping[str, Pose]):
    """Every robot's pose at one moment, kept as the numbers read (x, y, heading per robot, in
    the order of the index) and those rounded as `Pose.rounded` rounds them: a Pose is built
    only for a robot asked for. Building one per robot and rounding each was a fifth of the
    world's Python at 32 robots, every iteration (docs/benchmarks.md)."""

    def __init__(self, index: Mapping[str, int], numbers: list[float], rounded: list[float]):
        self._index, self._numbers, self._rounded = index, numbers, rounded

    @classmethod
    def of(cls, poses: Mapping[str, Pose]) -> PoseTable:
        index = {robot_id: i for i, robot_id in enumerate(poses)}
        numbers = [v for p in poses.values() for v in (p.x_m, p.y_m, p.heading_rad)]
        return cls(index, numbers, [v for p in poses.values() for v in p.rounded()])

    def __getitem__(self, robot_id: str) -> Pose:
        at = 3 * self._index[robot_id]
        return Pose(*self._numbers[at : at + 3])

    def __iter__(self) -> Iterator[str]:
        return iter(self._index)

    def __len__(self) -> int:
        return len(self._index)

    def rounded(self) -> dict[str, Rounded]:
        cells = iter(self._rounded)
        return dict(zip(self._index, zip(cells, cells, cells, strict=True), strict=True))

    def rounded_of(self, robot_id: str) -> Rounded:
        at = 3 * self._index[robot_id]
        x_m, y_m, heading_rad = self._rounded[at : at + 3]
        return (x_m, y_m, heading_rad)

    def numbers_of(self, robot_ids: Sequence[str]) -> tuple[float, ...]:
        """The poses of `robot_ids` as one row: x, y, heading, x, y, ..."""
        at = [3 * self._index[r] for r in robot_ids]
        return tuple(v for i in at for v in self._numbers[i : i + 3])
