"""Which learner a game's robots use, and its parameters (`talkbots learners` lists them)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from schemas.flags import Flag
from schemas.task import StrictModel

LearnerName = Literal[
    "ie",
    "ie-stay",
    "ie-forget",
    "ucb1",
    "thompson",
    "sweep",
    "odometer",
    "holistic",
    "compositional",
]
#: The compositional scenario's learners: both interval estimation, over different tables.
STRUCTURED_LEARNERS = ("holistic", "compositional")


class LearnerSettings(StrictModel):
    name: Annotated[LearnerName, Flag("--learner", help="See `talkbots learners`.")] = "ie"
    z: Annotated[
        float, Field(gt=0, allow_inf_nan=False), Flag("--z", help="IE's z: how wide its bound.")
    ] = 1.96
    formula: Annotated[
        Literal["wilson", "printed"],
        Flag(help="IE bound's denominator: 1+z^2/n or the paper's 1+z^2/(2n)."),
    ] = "wilson"
    forgetting: Annotated[
        float, Field(gt=0, le=1), Flag(help="ie-forget's fading factor per update.")
    ] = 0.8
    exploration: Annotated[
        float, Field(gt=0, allow_inf_nan=False), Flag(help="ucb1's exploration constant.")
    ] = 2.0
