"""What the leader and a follower do their own way: the leader takes its cue and says a word;
a follower listens to the leader's radio (acting on silence when a transmission never comes)
and acts on what it heard."""

from __future__ import annotations

from agents.brains import Follower, Leader, make_follower, make_leader
from agents.clock import WALL_CLOCK, Clock
from agents.node import RobotNode
from agents.radio import RadioLink
from agents.randomness import DecisionSource
from agents.step import listen, respond, speak
from bus import keys
from bus.port import BusPort
from schemas.messages import Action, RadioFrame, Turn
from schemas.names import LEADER_ID
from schemas.processes import RobotOptions
from schemas.settings import GameSettings


class LeaderNode(RobotNode):
    brain: Leader | None

    def _make_brain(self, settings: GameSettings, decisions: DecisionSource) -> None:
        self.brain = make_leader(settings, decisions)

    def _take_turn(self, turn: Turn) -> bool:
        n_cues = None if self.settings is None else self.settings.n_cues
        if turn.cue is None or (n_cues is not None and turn.cue >= n_cues):
            self.counters["invalid_cue"] += 1
            self.log.warning("dropped a turn with cue %s (%s cues)", turn.cue, n_cues)
            return False
        self.inputs.cue[turn.iteration] = turn.cue
        return True

    def _decide(self, settings: GameSettings, iteration: int) -> None:
        if iteration not in self.inputs.cue or self.brain is None:
            return
        cue = self.inputs.cue.pop(iteration)
        speech = speak(self.brain, settings, iteration=iteration, cue=cue)
        decision = speech.decision
        self.awaiting = (iteration, cue, decision)
        run, instance, robot_id = self.run, self.instance, self.robot_id
        radio = RadioFrame(
            run=run, iteration=iteration, instance=instance, sender=robot_id, packets=speech.packets
        )
        action = Action(
            run=run,
            iteration=iteration,
            instance=instance,
            robot=robot_id,
            action=decision.action,
            word=decision.word,
        )
        self.sent = (radio, action)
        self._send_radio(radio)
        self._send_action(action)
        self.counters["decisions"] += 1


class FollowerNode(RobotNode):
    brain: Follower | None

    def _subscribe_role_inputs(self) -> None:
        # Before the token, like every input: a subscription declared later may not have
        # reached the leader when it says its first word.
        self.bus.subscribe(
            keys.radio_tx(self.run, self.options.leader_id), RadioFrame, self.on_radio
        )
        self.bus.subscribe(keys.followers_turn(self.run), Turn, self.on_turn)

    def _make_brain(self, settings: GameSettings, decisions: DecisionSource) -> None:
        self.brain = make_follower(settings, decisions, index=self.index)
        leader = settings.leader_id
        faults = settings.radio.faults(leader, self.robot_id)
        self.link = RadioLink(faults, decisions, 0, self.index)
        if leader != self.options.leader_id:
            self.log.warning(
                "the game's leader is %s, not %s: listening late", leader, self.options.leader_id
            )
            self.bus.subscribe(keys.radio_tx(self.run, leader), RadioFrame, self.on_radio)

    def _take_turn(self, turn: Turn) -> bool:
        self.inputs.turn_came_at.setdefault(turn.iteration, self.clock.now())
        return True

    def on_radio(self, radio: RadioFrame) -> None:
        if self._foreign(radio):
            return
        with self._lock:
            leader = LEADER_ID if self.settings is None else self.settings.leader_id
            leader_instance = self.presence.roster.get(leader)
            if leader_instance is not None and radio.instance != leader_instance:
                self.counters["radio_from_impostor"] += 1
                self.log.warning("ignored radio from %s instance %s", radio.sender, radio.instance)
                return
            if self.settings is None:
                self.counters["before_start"] += 1
                return
            if self._stale(radio.iteration):
                return
            if radio.iteration in self.inputs.transmission:
                self.counters["duplicate_transmission"] += 1
                return
            self.inputs.transmission[radio.iteration] = radio.packets
            self._pump()

    def expire_silent_transmissions(self, *, timeout_secs: float) -> None:
        """A follower whose iteration started timeout_secs ago without a transmission acts on
        silence: the bus lost the transmission (the simulated air never does this), which is
        counted apart, and the run goes on instead of hanging. With no leader present at all
        it acts on silence at once."""
        with self._lock:
            now = self.clock.now()
            leader = LEADER_ID if self.settings is None else self.settings.leader_id
            leader_away = self.brain is not None and not self.presence.leader_present(leader)
            for iteration, started in sorted(self.inputs.turn_came_at.items()):
                overdue = leader_away or now - started > timeout_secs
                unheard = iteration not in self.inputs.transmission
                if overdue and unheard and iteration > self.learned_through:
                    self.counters["transmissions_missing"] += 1
                    self.log.warning("no transmission for iteration %d", iteration)
                    self.inputs.transmission[iteration] = ()
            self._pump()

    def _decide(self, settings: GameSettings, iteration: int) -> None:
        if iteration not in self.inputs.transmission or self.link is None or self.brain is None:
            return
        reading = self.inputs.readings.get(iteration)
        if settings.contexts > 1 and reading is None:
            return  # the context comes from this iteration's readings
        packets = self.inputs.transmission.pop(iteration)
        light = None if reading is None else reading.light_level
        hearing = listen(self.link, settings, packets, iteration=iteration, light_level=light)
        response = respond(self.brain, hearing, iteration=iteration)
        self.awaiting = (iteration, response.row, response.action)
        action = Action(
            run=self.run,
            iteration=iteration,
            robot=self.robot_id,
            instance=self.instance,
            action=response.action,
            heard=hearing.utterance,
        )
        self.sent = (None, action)
        self._send_action(action)
        self.counters["decisions"] += 1


def robot_node(
    bus: BusPort, options: RobotOptions, *, instance: str | None = None, clock: Clock = WALL_CLOCK
) -> LeaderNode | FollowerNode:
    """The node of the robot these options describe: the leader's or a follower's."""
    role = LeaderNode if options.role == "leader" else FollowerNode
    return role(bus, options, instance=instance, clock=clock)
