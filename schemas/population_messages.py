"""The messages of a distributed population: arenas and the robots they hold
(docs/populations.md says which key carries which)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from schemas.messages import Count, Message, Name, Reward
from schemas.population import GameRecord

Round = Annotated[int, Field(ge=1)]
Index = Annotated[int, Field(ge=0)]


class PopulationTurn(Message):
    """Arena -> a robot it holds that plays this round: as the speaker (the cue, and whom to
    radio) or as a hearer (of which speaker)."""

    kind: Literal["population_turn"] = "population_turn"
    round: Round
    arena: Index
    robot: Index
    cue: Count | None = None
    hearers: tuple[Index, ...] = ()
    speaker: Index | None = None
    #: The round of the robot's game before this one, wherever it played it (0: none). The
    #: arenas do not wait for each other: a migrant's turn here may come before its last turn
    #: in the arena it left, and it plays this one only once it has learned from that game.
    previous: Count = 0
    #: A hearer's turn sent again (the hearer came back mid-round): the speaker's word, when
    #: the arena has it, for its radio will not come again.
    word: Count | None = None
    #: The reinforcement of the robot's game of the round before, when it played that game in
    #: this arena (otherwise it came on its own, as it does after the last round).
    reinforced_round: Round | None = None
    reinforcement_before: Reward | None = None


class PopulationRadio(Message):
    """Speaker -> a hearer: the word said this round (a population's radio is perfect)."""

    kind: Literal["population_radio"] = "population_radio"
    round: Round
    speaker: Index
    word: Count


class PopulationAction(Message):
    """Robot -> its arena: what it did this round (and, the speaker, what it said)."""

    kind: Literal["population_action"] = "population_action"
    round: Round
    arena: Index
    robot: Index
    action: Count
    word: Count | None = None


class PopulationReinforcement(Message):
    """Arena -> each robot of a game: the game's reinforcement."""

    kind: Literal["population_reinforcement"] = "population_reinforcement"
    round: Round
    robot: Index
    reinforcement: Reward


class PopulationEnd(Message):
    """Arena -> its robots and the others: it has played its last round."""

    kind: Literal["population_end"] = "population_end"
    arena: Index
    rounds: Round


class PopulationTable(Message):
    """Robot -> anyone: its two tables at the end (the audit replays the games against them)."""

    kind: Literal["population_table"] = "population_table"
    robot: Index
    instance: Name
    speaker_successes: tuple[tuple[float, ...], ...]
    speaker_tries: tuple[tuple[float, ...], ...]
    hearer_successes: tuple[tuple[float, ...], ...]
    hearer_tries: tuple[tuple[float, ...], ...]


class PopulationRecover(Message):
    """Robot -> every arena. With `before`, before its first game after a start: the games it
    played after round `after` and before round `before` (a restarted robot's checkpoint is
    older). Without, when it starts and while it waits: send me my turn again if you await me
    (a turn sent while it was away is gone)."""

    kind: Literal["population_recover"] = "population_recover"
    robot: Index
    after: Count = 0
    before: Round | None = None


class PopulationHistory(Message):
    """Arena -> a recovering robot: its games of those rounds played in this arena."""

    kind: Literal["population_history"] = "population_history"
    robot: Index
    arena: Index
    before: Round
    games: tuple[tuple[Round, GameRecord], ...]


class ArenaLog(Message):
    """Arena -> arena 0, after its last round: every line of its log (JSON), so that the host
    of arena 0 holds the whole run's records however the arenas are spread over hosts."""

    kind: Literal["arena_log"] = "arena_log"
    arena: Index
    lines: tuple[str, ...]


POPULATION_MESSAGES: tuple[type[Message], ...] = (
    PopulationTurn,
    PopulationRadio,
    PopulationAction,
    PopulationReinforcement,
    PopulationEnd,
    PopulationTable,
    PopulationRecover,
    PopulationHistory,
    ArenaLog,
)
