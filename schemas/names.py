"""The names of a game's things: robots by index, actions, words, manners."""

from __future__ import annotations

from schemas.task import ACTION_NAMES

#: The compositional scenario's modifiers: a manner, as a factor of the wheels' usual speed.
MANNERS: tuple[tuple[str, float], ...] = (
    ("slowly", 0.5),
    ("quickly", 1.5),
    ("briskly", 1.0),
    ("very-slowly", 0.25),
    ("very-quickly", 2.0),
    ("gently", 0.75),
)
MAX_VERBS = len(ACTION_NAMES)


#: A run id, robot id or instance: what a key segment may hold.
NAME_PATTERN = r"^[A-Za-z0-9_.-]{1,64}$"
#: The ids on the bus that are not followers: the leader (robot 0) and the world.
LEADER_ID = "leader"
WORLD_ID = "world"


def robot_ids(robots: int) -> list[str]:
    """Robot ids by index: the leader first, then followers f1, f2, ..."""
    return [LEADER_ID, *(f"f{i}" for i in range(1, robots))]


def robot_index(robot_id: str) -> int:
    """leader -> 0, f1 -> 1, f2 -> 2, ..."""
    if robot_id == LEADER_ID:
        return 0
    if robot_id.startswith("f") and robot_id[1:].isdigit() and int(robot_id[1:]) >= 1:
        return int(robot_id[1:])
    raise ValueError(f"robot id {robot_id!r} is neither 'leader' nor f1, f2, ...")


def action_name(action: int) -> str:
    return ACTION_NAMES[action] if action < len(ACTION_NAMES) else f"action-{action}"


def word_name(word: int, words: int) -> str:
    """The paper's two words are high and low; bigger vocabularies are numbered."""
    if words == 2:
        return ("low", "high")[word]
    return f"w{word}"
