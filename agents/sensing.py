"""The robot's sensor module logic: readings discretised into the context a follower learns in."""

from __future__ import annotations

#: Photocell readings at or above this are "in the light".
LIGHT_THRESHOLD = 0.5
CONTEXT_NAMES = ("in the dark", "in the light")


def light_context(light_level: float, *, contexts: int) -> int:
    """0 in the dark, 1 in the light; always 0 when the follower uses no context."""
    if contexts == 1:
        return 0
    return int(light_level >= LIGHT_THRESHOLD)


def context_name(context: int, *, contexts: int) -> str:
    return "" if contexts == 1 else CONTEXT_NAMES[context]
