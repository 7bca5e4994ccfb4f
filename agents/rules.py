"""Every learning rule by name: what `--learner` and `talkbots learners` offer."""

from __future__ import annotations

from agents.enumerators import Odometer, Sweep
from agents.learners import (
    UCB1,
    ForgettingIntervalEstimation,
    Formula,
    IntervalEstimation,
    Rule,
    ThompsonSampling,
    WinStayIntervalEstimation,
)

RULES: dict[str, type[Rule]] = {
    rule.name: rule
    for rule in (
        IntervalEstimation,
        WinStayIntervalEstimation,
        ForgettingIntervalEstimation,
        UCB1,
        ThompsonSampling,
        Sweep,
        Odometer,
    )
}

#: Patience and cycles are capped so a long chain of robots still moves.
MAX_PATIENCE = 1_000_000


def make_rule(
    name: str,
    *,
    z: float = 1.96,
    formula: Formula = "wilson",
    forgetting: float = 0.8,
    exploration: float = 2.0,
    level: int = 0,
    robots: int = 2,
    actions: int = 2,
    block: int = 0,
    hold: int = 1,
) -> Rule:
    """The rule called `name`, with the parameters that apply to it. The enumerating rules need
    the robot's place in the chain: `level` 0 for the last follower up to robots-1 for the
    leader, each of its digits taking `actions` values."""
    if name == "ie":
        return IntervalEstimation(z=z, formula=formula)
    if name == "ie-stay":
        return WinStayIntervalEstimation(z=z, formula=formula)
    if name == "ie-forget":
        return ForgettingIntervalEstimation(z=z, formula=formula, forgetting=forgetting)
    if name == "ucb1":
        return UCB1(exploration=exploration)
    if name == "thompson":
        return ThompsonSampling()
    if name == "sweep":
        return Sweep(patience=min(actions**level, MAX_PATIENCE), block=block)
    if name == "odometer":
        return Odometer(
            level=level,
            robots=robots,
            actions=actions,
            block=block,
            hold=hold,
            patience=min(actions**level, MAX_PATIENCE),
            cycle=min(actions**robots, MAX_PATIENCE),
        )
    raise ValueError(f"unknown learner {name!r} (known: {', '.join(RULES)})")
