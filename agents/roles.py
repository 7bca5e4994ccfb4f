"""What the leader and a follower do their own way: the leader takes its cue and says a word;
a follower listens to the leader's radio (acting on silence when a transmission never comes)
and acts on what it heard.

Iterations in order take a few steps (the roles' `_turn_in_order`, a follower's
`_radio_in_order`; a follower only if it hears one word and tells no contexts apart): the same
arithmetic and messages as the node's general steps, which take everything else (the first
turn, a robot that came back, a stop, a late or repeated message). A robot's work runs with
its caches cold after every wake-up, so every call it does not make counts: 6-7% of a
follower's CPU at 32 robots (docs/benchmarks.md)."""

from __future__ import annotations

from agents.brains import (
    Follower,
    FollowerBrain,
    Leader,
    LeaderDecision,
    make_follower,
    make_leader,
)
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
    #: Whether the iterations in order take the few steps (only tests turn them off).
    in_order_path = True

    def _make_brain(self, settings: GameSettings, decisions: DecisionSource) -> None:
        self.brain = make_leader(settings, decisions)

    def _brain_learns(self, cue: int, decided: int | LeaderDecision, reinforcement: int) -> None:
        assert self.brain is not None and isinstance(decided, LeaderDecision)
        self.brain.learn(cue, decided, reinforcement)

    def on_turn(self, turn: Turn) -> None:
        if self.in_order_path and turn.run == self.run and self.settings is not None:
            with self._lock:
                if self._turn_in_order(turn):
                    return
        super().on_turn(turn)

    def _turn_in_order(self, turn: Turn) -> bool:
        """Iteration t's turn, carrying t-1's reinforcement for the decision awaiting it: learn,
        then say the word for t's cue. False, having done nothing, for any other case."""
        assert self.settings is not None
        cue, reinforcement, awaiting = turn.cue, turn.reinforcement_before, self.awaiting
        if not self._learns_in_order(turn) or cue is None or cue >= self.settings.n_cues:
            return False
        assert awaiting is not None and reinforcement is not None
        self._learn(awaiting, reinforcement)
        self._learned(turn.iteration - 1)
        self._speak(self.settings, turn.iteration, cue)
        return True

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
        self._speak(settings, iteration, self.inputs.cue.pop(iteration))

    def _speak(self, settings: GameSettings, iteration: int, cue: int) -> None:
        assert self.brain is not None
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
    #: Whether this follower's iterations in order may take the few steps (set at the start).
    in_order_path = False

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
        self.in_order_path = (
            type(self.brain) is FollowerBrain
            and settings.contexts == 1
            and settings.composition is None
        )
        if leader != self.options.leader_id:
            self.log.warning(
                "the game's leader is %s, not %s: listening late", leader, self.options.leader_id
            )
            self.bus.subscribe(keys.radio_tx(self.run, leader), RadioFrame, self.on_radio)

    def on_turn(self, turn: Turn) -> None:
        if self.in_order_path and turn.run == self.run:
            with self._lock:
                if self._turn_in_order(turn):
                    return
        super().on_turn(turn)

    def _turn_in_order(self, turn: Turn) -> bool:
        """Iteration t's turn, carrying t-1's reinforcement for the decision awaiting it: learn,
        then act if t's transmission is in. False, having done nothing, for any other case."""
        iteration, reinforcement, awaiting = (
            turn.iteration,
            turn.reinforcement_before,
            self.awaiting,
        )
        if not self._learns_in_order(turn):
            return False
        assert awaiting is not None and reinforcement is not None
        self._learn(awaiting, reinforcement)
        self._learned(iteration - 1)
        inputs = self.inputs
        inputs.turn_came_at.setdefault(iteration, self.clock.now())
        packets = inputs.transmission.pop(iteration, None)
        if packets is not None:
            self._act_on(iteration, packets)
        return True

    def _radio_in_order(self, radio: RadioFrame) -> bool:
        """The leader's transmission for the iteration after the last learned (act on it) or
        for the one after the decision awaiting its reinforcement (keep it). False, having done
        nothing, for any other case."""
        assert self.settings is not None
        iteration, inputs, awaiting = radio.iteration, self.inputs, self.awaiting
        if (
            radio.instance != self.presence.roster.get(self.settings.leader_id)
            or iteration in inputs.transmission
        ):
            return False
        if awaiting is None and iteration == self.learned_through + 1:
            self._act_on(iteration, radio.packets)
            return True
        if awaiting is not None and awaiting[0] == iteration - 1 == self.learned_through + 1:
            inputs.transmission[iteration] = radio.packets
            return True
        return False

    def _act_on(self, iteration: int, packets: tuple[int, ...]) -> None:
        """Hear one word, in no context, and act on it."""
        settings, link, brain = self.settings, self.link, self.brain
        assert settings is not None and link is not None and brain is not None
        word = link.receive(packets, iteration=iteration, words=settings.n_words)
        row = settings.follower_row(word)
        self._act(iteration, row, brain.decide(iteration, row), heard=word)

    def _brain_learns(self, row: int, decided: int | LeaderDecision, reinforcement: int) -> None:
        assert self.brain is not None and isinstance(decided, int)
        self.brain.learn(row, decided, reinforcement)

    def _take_turn(self, turn: Turn) -> bool:
        self.inputs.turn_came_at.setdefault(turn.iteration, self.clock.now())
        return True

    def on_radio(self, radio: RadioFrame) -> None:
        if self.in_order_path and radio.run == self.run:
            with self._lock:
                if self._radio_in_order(radio):
                    return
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
            decided = None if self.awaiting is None else self.awaiting[0]
            for iteration, started in sorted(self.inputs.turn_came_at.items()):
                overdue = leader_away or now - started > timeout_secs
                unheard = iteration not in self.inputs.transmission and iteration != decided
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
        self._act(iteration, response.row, response.action, heard=hearing.utterance)

    def _act(self, iteration: int, row: int, decided: int, *, heard: int | None) -> None:
        self.awaiting = (iteration, row, decided)
        action = Action(
            run=self.run,
            iteration=iteration,
            robot=self.robot_id,
            instance=self.instance,
            action=decided,
            heard=heard,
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
