"""One robot's step of an iteration, the same wherever it is played (a robot process, the
scalar engine, the PettingZoo environment): the leader turns its cue into an action and the
packets of its word; a follower turns the packets its radio received, and its light, into the
words it heard, its table row, and an action. Pure: randomness comes in with the brains."""

from __future__ import annotations

from dataclasses import dataclass

from agents.brains import Follower, Leader, LeaderDecision
from agents.radio import RadioLink, hear, say
from agents.sensing import light_context
from schemas.settings import GameSettings


@dataclass(frozen=True)
class Speech:
    decision: LeaderDecision
    packets: tuple[int, ...]


@dataclass(frozen=True)
class Hearing:
    #: Each word of the utterance as received (None: not heard whole).
    words: tuple[int | None, ...]
    #: The situation the follower tells apart by its own sensors (0 without context).
    context: int
    #: The utterance heard, None unless every word was.
    utterance: int | None


@dataclass(frozen=True)
class Response:
    row: int
    action: int


def speak(leader: Leader, settings: GameSettings, *, iteration: int, cue: int) -> Speech:
    decision = leader.decide(iteration, cue)
    return Speech(decision, say(settings, decision.word))


def listen(
    link: RadioLink,
    settings: GameSettings,
    packets: tuple[int, ...],
    *,
    iteration: int,
    light_level: float | None,
) -> Hearing:
    """What a follower makes of a transmission; light_level None: no reading (no context)."""
    words = hear(link, settings, packets, iteration=iteration)
    context = 0 if light_level is None else light_context(light_level, contexts=settings.contexts)
    return Hearing(words, context, settings.utterance(words))


def respond(follower: Follower, hearing: Hearing, *, iteration: int) -> Response:
    row = follower.row(hearing.words, hearing.context)
    return Response(row, follower.decide(iteration, row))
