"""Every message on the bus: one strict, frozen pydantic model each, with a kind tag and a schema
version. `docs/protocol.md` says which key carries which message and in what order."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, Field, model_validator

from schemas.base import STRICT
from schemas.names import NAME_PATTERN
from schemas.settings import GameSettings
from schemas.task import Task

#: 2: one turn per robot and iteration replaced the cue, tick and sensors messages.
#: 3: readings only when the game uses them; the followers' turn without them is one message.
SCHEMA_VERSION = 3

#: A run, robot or instance id: one chunk of a key expression (no '/', no wildcards, nothing
#: zenoh would read as syntax).
Name = Annotated[str, Field(pattern=NAME_PATTERN)]
Iteration = Annotated[int, Field(ge=1)]
Count = Annotated[int, Field(ge=0)]
Finite = Annotated[float, Field(allow_inf_nan=False)]
Reward = Annotated[int, Field(ge=0, le=1)]


class Message(BaseModel):
    model_config = STRICT
    schema_version: Literal[3] = 3
    run: Name


class SensorReading(BaseModel):
    """What a robot's sensors read at the start of an iteration."""

    model_config = STRICT
    bump_front: bool = False
    bump_rear: bool = False
    bump_left: bool = False
    bump_right: bool = False
    encoder_left_m: Finite = 0.0
    encoder_right_m: Finite = 0.0
    light_level: Finite = 0.0
    heat_level: Finite = 0.0
    infrared_robots: Count = 0


class Turn(Message):
    """World -> robots: iteration t begins. It carries all the world tells a robot: its sensor
    readings (when the game's decisions use them), the cue (to the leader only) and the
    reinforcement of t-1, which the robot learns from before it decides t. A turn with
    readings goes to each robot on its own key; without them, the followers' turn is one
    message to all of them (robot None)."""

    kind: Literal["turn"] = "turn"
    iteration: Iteration
    robot: Name | None = None
    sensors: SensorReading | None = None
    cue: Count | None = None
    #: The reinforcement of iteration - 1, unless the world sent it on its own already (before
    #: a pause or at the end) or there was none.
    reinforcement_before: Reward | None = None


class Action(Message):
    """Robot -> world: what the robot does this iteration (and, from the leader, what it said)."""

    kind: Literal["action"] = "action"
    iteration: Iteration
    robot: Name
    instance: Name
    action: Count
    word: Count | None = None
    heard: Count | None = None


class RadioFrame(Message):
    """Robot -> robots: one radio transmission, a word as 4-bit packets."""

    kind: Literal["radio"] = "radio"
    iteration: Iteration
    sender: Name
    instance: Name
    packets: tuple[Annotated[int, Field(ge=0, le=15)], ...]


class RadioStats(Message):
    """Receiver -> world, dashboards: the counters of one radio link (sender -> robot)."""

    kind: Literal["radio_stats"] = "radio_stats"
    iteration: Count
    robot: Name
    sender: Name
    packets_sent: Count
    packets_delivered: Count
    packets_dropped: Count
    packets_duplicated: Count
    packets_corrupted: Count
    packets_late: Count
    words_sent: Count
    words_heard: Count
    words_garbled: Count
    words_lost: Count
    final: bool = False


class Reinforcement(Message):
    """World -> every robot: the task-based reinforcement of an iteration, sent on its own
    only when no turn follows at once to carry it (the last iteration, a pause)."""

    kind: Literal["reinforcement"] = "reinforcement"
    iteration: Iteration
    reinforcement: Reward
    missing: tuple[Name, ...] = ()


class WorldState(Message):
    """World -> dashboards: the iterations played since the last state, in order, as columns:
    row i of each is iteration `iterations[i]`, a row's entries follow `robots` (the leader
    first). A few at a time (at most STATE_BATCH_SECS apart): a message per iteration cost the
    world and a dashboard more than drawing it, and an object per iteration more than its
    numbers (validating a batch of 35 took 5 us an iteration as objects, 2 as columns)."""

    kind: Literal["state"] = "state"
    scenario: str
    robots: tuple[Name, ...] = Field(min_length=2)
    iterations: tuple[Iteration, ...] = Field(min_length=1)
    cues: tuple[Count, ...]
    #: The leader's word (None: it said none, or its action did not come).
    words: tuple[Count | None, ...]
    reinforcements: tuple[Reward, ...]
    #: Each robot's action (None: it did not come in time: the robot was missing).
    actions: tuple[tuple[Count | None, ...], ...]
    #: The word each follower (robots[1:]) heard.
    heard: tuple[tuple[Count | None, ...], ...]
    #: Each robot's x, y (metres) and heading (radians) after the iteration, robot by robot.
    poses: tuple[tuple[Finite, ...], ...]

    @model_validator(mode="after")
    def _rectangular(self) -> WorldState:
        rows = len(self.iterations)
        columns = (self.cues, self.words, self.reinforcements, self.actions, self.heard)
        if any(len(column) != rows for column in (*columns, self.poses)):
            raise ValueError("every column needs a row per iteration")
        width = len(self.robots)
        if any(len(row) != width for row in self.actions):
            raise ValueError("an actions row needs an entry per robot")
        if any(len(row) != width - 1 for row in self.heard):
            raise ValueError("a heard row needs an entry per follower")
        if any(len(row) != 3 * width for row in self.poses):
            raise ValueError("a poses row needs x, y and heading per robot")
        return self


class TableSnapshot(Message):
    """Robot -> dashboard and world: the robot's learner table (rows x choices)."""

    kind: Literal["table"] = "table"
    iteration: Count
    robot: Name
    role: Literal["leader", "follower"]
    successes: tuple[tuple[Finite, ...], ...]
    tries: tuple[tuple[Finite, ...], ...]
    word_map: tuple[Count, ...] | None = None
    #: Row counts of the robot's tables, in order, when it has more than one (compositional:
    #: the verb table, then the modifier table); empty for one table.
    parts: tuple[Count, ...] = ()
    final: bool = False


#: The width of a robot's status line, as the paper's robots' LCD.
LCD_CHARACTERS = 16


class RobotLcd(Message):
    """Robot -> dashboards: its own status line for an iteration it learned from (as the
    paper's 16-character LCD), sent at most every LCD_MIN_SECS, only while someone listens."""

    kind: Literal["lcd"] = "lcd"
    iteration: Iteration
    robot: Name
    text: Annotated[str, Field(max_length=LCD_CHARACTERS)]


class Status(Message):
    """Robot -> world: presence details and counters; sent on start and when stopping."""

    kind: Literal["status"] = "status"
    robot: Name
    instance: Name
    role: Literal["leader", "follower"]
    pid: Annotated[int, Field(ge=1)]
    state: Literal["ready", "stopping"]
    counters: dict[str, Count] = {}


class RunControl(Message):
    """Launcher or world -> everyone: start, pause, resume, stop, change task."""

    kind: Literal["control"] = "control"
    command: Literal["start", "pause", "resume", "stop", "change-task"]
    settings: GameSettings | None = None
    task: Task | None = None
    #: With start: the instance of each robot id that the world accepted.
    roster: dict[Name, Name] | None = None
    #: With stop: the last iteration played; robots stop once they have learned from it.
    last_iteration: Count | None = None
    #: With stop: the robots whose final table and status the world holds; they may leave (a
    #: robot that left at once could take its last messages with it, under loss).
    acknowledged: tuple[Name, ...] = ()
    #: With a start sent mid-run (a robot came back): the iteration the world is playing; a
    #: returning robot takes up the run from the next one.
    playing: Count | None = None


ALL_MESSAGES: tuple[type[Message], ...] = (
    Turn,
    Action,
    RadioFrame,
    RadioStats,
    Reinforcement,
    TableSnapshot,
    RobotLcd,
    Status,
    RunControl,
    WorldState,
)
