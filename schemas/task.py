"""A task: for each cue, the appropriate action of every robot (leader first), and how it is
judged; read from TOML by action names or indices."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import BaseModel

from schemas.base import STRICT
from schemas.toml_files import read_toml

#: The paper's two actions first; larger action sets continue with the world's other motions.
ACTION_NAMES = ("spin", "straight", "turn-left", "turn-right", "back-up", "stop")


class StrictModel(BaseModel):
    model_config = STRICT


class Task(StrictModel):
    """For each cue, the appropriate action of each robot (leader first): shape cues x robots.

    judge: "choice" rewards the actions the robots chose; "motion" the actions their bodies were
    seen to make in the world (a robot against a wall that chose straight did not go straight).
    """

    appropriate: tuple[tuple[int, ...], ...]
    judge: Literal["choice", "motion"] = "choice"

    @classmethod
    def uniform(cls, *, cues: int, robots: int) -> Task:
        """The default task: on cue k every robot does action k."""
        return cls(appropriate=tuple(tuple(k for _ in range(robots)) for k in range(cues)))


def load_task(path: Path, *, action_names: tuple[str, ...] = ACTION_NAMES) -> Task:
    """Read a task from TOML: `appropriate = [["spin", "straight"], ...]`, a row per cue.

    Entries are action names or indices. Raises ValueError naming the file and the problem.
    """
    document = read_toml(path, "task file")
    unknown = set(document) - {"appropriate", "judge"}
    if unknown:
        raise ValueError(
            f"task file {path}: unknown key {sorted(unknown)[0]!r} (known: appropriate, judge)"
        )
    rows = document.get("appropriate")
    if not isinstance(rows, list) or not rows or not all(isinstance(r, list) for r in rows):
        raise ValueError(f"task file {path}: 'appropriate' must be a list of rows, one per cue")
    resolved: list[tuple[int, ...]] = []
    for cue, row in enumerate(rows):
        actions: list[int] = []
        for entry in row:
            if isinstance(entry, bool) or not isinstance(entry, int | str):
                raise ValueError(f"task file {path}: cue {cue}: {entry!r} is not an action")
            if isinstance(entry, str):
                if entry not in action_names:
                    raise ValueError(
                        f"task file {path}: cue {cue}: unknown action {entry!r} "
                        f"(known: {', '.join(action_names)})"
                    )
                entry = action_names.index(entry)
            actions.append(entry)
        resolved.append(tuple(actions))
    judge = document.get("judge", "choice")
    if judge not in ("choice", "motion"):
        raise ValueError(f"task file {path}: judge must be 'choice' or 'motion', not {judge!r}")
    return Task(appropriate=tuple(resolved), judge=judge)
