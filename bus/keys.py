"""The key space: every key expression is built here, nowhere else.

talkbots/{run}/world/reinforcement         Reinforcement  world -> robots (when no turn carries it)
talkbots/{run}/world/control               RunControl     world, launcher -> everyone
talkbots/{run}/world/state                 WorldState     world -> dashboards
talkbots/{run}/world/turn                  Turn           world -> every follower (no readings)
talkbots/{run}/robot/{id}/turn             Turn           world -> robot id
talkbots/{run}/robot/{id}/action           Action         robot id -> world
talkbots/{run}/robot/{id}/radio/tx         RadioFrame     robot id -> robots
talkbots/{run}/robot/{id}/table            TableSnapshot  robot id -> world, dashboards: final
talkbots/{run}/robot/{id}/table/live       TableSnapshot  robot id -> dashboards: periodic
talkbots/{run}/robot/{id}/radio/stats      RadioStats     robot id -> world, dashboards: final
talkbots/{run}/robot/{id}/radio/stats/live RadioStats     robot id -> dashboards: periodic
talkbots/{run}/robot/{id}/status           Status         robot id -> world
talkbots/{run}/robot/{id}/lcd              RobotLcd       robot id -> dashboards: its status line
talkbots/{run}/alive/{id}                  liveliness token of robot id (or "world")

A population's (docs/populations.md); robots by index, arenas by number:
talkbots/{run}/arena/{a}/action/{robot}    PopulationAction robot -> arena a
talkbots/{run}/arena/{a}/end               PopulationEnd    arena a -> everyone
talkbots/{run}/arena/{a}/log               ArenaLog         arena a -> arena 0: at the end
talkbots/{run}/arena/{a}/rounds            ArenaLog         arena a -> dashboards: each round's line
talkbots/{run}/member/{robot}/turn         PopulationTurn   arena -> robot
talkbots/{run}/member/{robot}/radio        PopulationRadio  speaker -> hearer
talkbots/{run}/member/{robot}/reinforcement PopulationReinforcement arena -> robot
talkbots/{run}/member/{robot}/table        PopulationTable  robot -> arena 0: final
"""

from __future__ import annotations

import re
import uuid

from schemas.names import NAME_PATTERN

ROOT = "talkbots"
_CHUNK = re.compile(NAME_PATTERN)
ANY = "*"


def new_instance() -> str:
    """A process's instance id: the last chunk of its presence token, new at every start."""
    return uuid.uuid4().hex[:12]


def _chunk(value: str, what: str) -> str:
    if value != ANY and not _CHUNK.match(value):
        raise ValueError(f"{what} {value!r} must be 1-64 characters of A-Z a-z 0-9 _ . -")
    return value


def world(run: str, topic: str) -> str:
    return f"{ROOT}/{_chunk(run, 'run id')}/world/{topic}"


def reinforcement(run: str) -> str:
    return world(run, "reinforcement")


def state(run: str) -> str:
    return world(run, "state")


def control(run: str) -> str:
    return world(run, "control")


def followers_turn(run: str) -> str:
    return world(run, "turn")


def robot(run: str, robot_id: str, topic: str) -> str:
    return f"{ROOT}/{_chunk(run, 'run id')}/robot/{_chunk(robot_id, 'robot id')}/{topic}"


def turn(run: str, robot_id: str) -> str:
    return robot(run, robot_id, "turn")


def action(run: str, robot_id: str) -> str:
    return robot(run, robot_id, "action")


def radio_tx(run: str, robot_id: str) -> str:
    return robot(run, robot_id, "radio/tx")


def radio_stats(run: str, robot_id: str) -> str:
    return robot(run, robot_id, "radio/stats")


def table(run: str, robot_id: str) -> str:
    return robot(run, robot_id, "table")


def lcd(run: str, robot_id: str) -> str:
    return robot(run, robot_id, "lcd")


def live(key: str) -> str:
    """The key of the periodic snapshots beside a final one's (a table's, radio counters')."""
    return f"{key}/live"


def status(run: str, robot_id: str) -> str:
    return robot(run, robot_id, "status")


def alive(run: str, robot_id: str) -> str:
    return f"{ROOT}/{_chunk(run, 'run id')}/alive/{_chunk(robot_id, 'robot id')}"


def arena(run: str, number: int | str, topic: str) -> str:
    return f"{ROOT}/{_chunk(run, 'run id')}/arena/{number}/{topic}"


def member(run: str, robot: int | str, topic: str) -> str:
    return f"{ROOT}/{_chunk(run, 'run id')}/member/{robot}/{topic}"


def last_chunk(key: str) -> str:
    return key.rsplit("/", 1)[-1]
