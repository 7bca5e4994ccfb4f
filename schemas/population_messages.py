"""The messages of a distributed population: arenas and the robots they hold
(docs/populations.md says which key carries which)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from schemas.messages import Count, Message, Name, Reward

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


class ArenaMoves(Message):
    """Arena -> every arena: the robots leaving it after a round, and where to."""

    kind: Literal["arena_moves"] = "arena_moves"
    round: Round
    arena: Index
    departures: tuple[tuple[Index, Index], ...]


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


POPULATION_MESSAGES: tuple[type[Message], ...] = (
    PopulationTurn,
    PopulationRadio,
    PopulationAction,
    PopulationReinforcement,
    ArenaMoves,
    PopulationEnd,
    PopulationTable,
)
