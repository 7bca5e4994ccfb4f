"""The scenarios (`--scenario`, `talkbots scenarios`): one registry, a line each."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

ScenarioName = Literal["paper", "bright-dark-warm", "context-words", "compositional"]


@dataclass(frozen=True)
class ScenarioShape:
    """What a scenario fixes about the game: its cues, default words and actions, the contexts
    followers can tell apart, and the actions that solve each cue (for everyone)."""

    summary: str
    cues: int | None
    words: int | None
    actions: int | None
    contexts: int
    solution: tuple[int, ...] | None


SCENARIOS: dict[str, ScenarioShape] = {
    "paper": ScenarioShape(
        "the instructor's cues of the paper's section 3: cue k asks every robot for action k",
        None,
        None,
        None,
        1,
        None,
    ),
    "bright-dark-warm": ScenarioShape(
        "the world gives the cue (the zone the troupe stands in) and rewards reaching the next "
        "zone: from bright to dark, from dark to warm",
        2,
        2,
        6,
        1,
        (1, 4),
    ),
    "context-words": ScenarioShape(
        "4 behaviours, 2 words: followers must read the word by the light they stand in",
        4,
        2,
        4,
        2,
        None,
    ),
    "compositional": ScenarioShape(
        "cues are verb x modifier (a motion and its speed); the leader says a two-word utterance "
        "and everyone must make that motion at that speed",
        None,
        None,
        None,
        1,
        None,
    ),
}
