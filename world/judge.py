"""Judging an action from what physically happened, not from what the robot chose."""

from __future__ import annotations

import math

from world.physics import WHEEL_SPEED_M_PER_S
from world.poses import Pose

#: A spin turns the robot by more than this with little travel.
SPIN_MIN_TURN_RAD = 0.5
STILL_MAX_TRAVEL_M = 0.03
STRAIGHT_MAX_TURN_RAD = 0.15
#: Going straight or backing up must cover at least this share of the commanded distance.
MIN_TRAVEL_SHARE = 0.5


def wrapped(angle_rad: float) -> float:
    return (angle_rad + math.pi) % (2 * math.pi) - math.pi


def observed_action(before: Pose, after: Pose, *, interval_secs: float) -> int | None:
    """The action (index into ACTION_NAMES) the motion looks like; None if none fits.

    A robot pressed against a wall that chose "straight" did not go straight: it stopped.
    """
    dx, dy = after.x_m - before.x_m, after.y_m - before.y_m
    travel = math.hypot(dx, dy)
    forward = dx * math.cos(before.heading_rad) + dy * math.sin(before.heading_rad)
    turned = wrapped(after.heading_rad - before.heading_rad)
    commanded = WHEEL_SPEED_M_PER_S * interval_secs
    if travel < STILL_MAX_TRAVEL_M:
        if abs(turned) > SPIN_MIN_TURN_RAD:
            return 0  # spin
        if abs(turned) < STRAIGHT_MAX_TURN_RAD:
            return 5  # stop
        return None
    if abs(turned) < STRAIGHT_MAX_TURN_RAD:
        if forward > MIN_TRAVEL_SHARE * commanded:
            return 1  # straight
        if forward < -MIN_TRAVEL_SHARE * commanded:
            return 4  # back-up
        return None
    return 2 if turned > 0 else 3  # turn-left, turn-right
