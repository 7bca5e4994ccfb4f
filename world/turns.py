"""The turns of an iteration: the leader's with the cue, and the followers', each on its own key
when it carries readings, else one message for all of them (one put where one per follower
cost the world of 32 robots a millisecond an iteration). Kept, to send again to a robot that
comes back."""

from __future__ import annotations

from bus import keys
from bus.port import BusPort
from schemas.messages import SensorReading, Turn


class Turns:
    def __init__(self, bus: BusPort, *, run: str, robot_ids: list[str]) -> None:
        self.run = run
        self.leader, *self.followers = robot_ids
        self._send = {robot_id: bus.sender(keys.turn(run, robot_id)) for robot_id in robot_ids}
        self._send_followers = bus.sender(keys.followers_turn(run))
        #: This iteration's turns by robot, but for the followers' one turn when it has none.
        self._own: dict[str, Turn] = {}
        self._followers: Turn | None = None

    def send(
        self,
        iteration: int,
        *,
        cue: int,
        readings: dict[str, SensorReading],
        reinforcement_before: int | None,
    ) -> None:
        """Send every robot its turn; readings, when given, go to each robot in its own."""
        turn = Turn(run=self.run, iteration=iteration, reinforcement_before=reinforcement_before)
        leader = self.leader
        update = {"robot": leader, "cue": cue, "sensors": readings.get(leader)}
        self._own = {leader: turn.model_copy(update=update)}
        self._followers = None if readings else turn
        if readings:
            for robot_id in self.followers:
                update = {"robot": robot_id, "sensors": readings[robot_id]}
                self._own[robot_id] = turn.model_copy(update=update)
            self.send_again([leader, *self.followers])
        else:
            self.send_again([leader])
            self._send_followers(turn)

    def send_again(self, robot_ids: list[str]) -> None:
        """Send these robots this iteration's turns, each on its own key."""
        for robot_id in robot_ids:
            turn = self._own.get(robot_id)
            if turn is None and self._followers is not None:
                turn = self._followers.model_copy(update={"robot": robot_id})
            if turn is not None:
                self._send[robot_id](turn)
