"""A population robot's learning core: one speaker table and one hearer table for its whole
life, whichever role each game gives it. Pure: no I/O, the randomness passed in."""

from __future__ import annotations

from agents.brains import decode_pair, learned_choice, rule_for_robot
from agents.randomness import DecisionSource, Purpose
from agents.table import TableLearner
from schemas.population import GameRecord
from schemas.settings import GameSettings

#: Robot coordinates of a population's draws: its robots' decisions and moves, its arenas'
#: cues. Apart from a troupe's (0..1023, the world's 0xFFFF, the radio links' from 0x10000).
POPULATION_ROBOT_BASE = 0x100000
ARENA_BASE = 0x200000


def robot_coordinate(index: int) -> int:
    return POPULATION_ROBOT_BASE + index


class PopulationBrain:
    """Speaker: cue -> (action, word), as a troupe's leader in pair mode; hearer: word ->
    action, as a follower (a row per word and one for silence). `game` is the game of K robots;
    the speaker's rule is the leader's, the hearer's the first follower's."""

    def __init__(self, game: GameSettings, decisions: DecisionSource, *, index: int) -> None:
        self.game = game
        self.decisions = decisions
        self.coordinate = robot_coordinate(index)
        self.speaker = TableLearner(
            rule_for_robot(game, 0), rows=game.n_cues, choices=game.leader_choices
        )
        self.hearer = TableLearner(
            rule_for_robot(game, 1), rows=game.follower_rows, choices=game.n_actions
        )

    @property
    def tables(self) -> tuple[TableLearner, ...]:
        return (self.speaker, self.hearer)

    def speak(self, round_: int, cue: int) -> tuple[int, int, int]:
        """(action, word, choice) for a cue in a round where this robot speaks."""
        noise = self._noise(round_, self.speaker)
        choice = self.speaker.choose(cue, noise)
        action, word = decode_pair(choice, self.game.n_actions)
        return action, word, choice

    def hear(self, round_: int, word: int | None) -> tuple[int, int]:
        """(row, action) for a word heard (None: silence) in a round where this robot hears."""
        row = self.game.follower_row(word)
        return row, self.hearer.choose(row, self._noise(round_, self.hearer))

    def _noise(self, round_: int, table: TableLearner) -> list[float]:
        # A robot plays one game a round: (robot, round) names its decision.
        return self.decisions.uniform_list(
            self.coordinate, round_, Purpose.CHOICE, table.noise_width
        )

    def learn_spoken(self, cue: int, choice: int, reinforcement: int) -> None:
        self.speaker.update(cue, choice, reinforcement)

    def learn_heard(self, row: int, action: int, reinforcement: int) -> None:
        self.hearer.update(row, action, reinforcement)

    def learn_from(self, game: GameRecord, robot: int) -> None:
        """Learn this robot's part of a game played (robot: whose brain this is): what it
        chose and the game's reinforcement, as it learned when it played it."""
        if game.word < 0:
            return
        if game.speaker == robot and game.action >= 0:
            choice = game.word * self.game.n_actions + game.action
            self.learn_spoken(game.cue, choice, game.reinforcement)
        for hearer, action in zip(game.hearers, game.hearer_actions, strict=True):
            if hearer == robot and action >= 0:
                self.learn_heard(self.game.follower_row(game.word), action, game.reinforcement)

    def says(self) -> list[tuple[int, int] | None]:
        """Per cue, the (action, word) learned (greedy); None while none has succeeded."""
        said: list[tuple[int, int] | None] = []
        for cue in range(self.game.n_cues):
            choice = learned_choice(*self.speaker.row(cue))
            said.append(None if choice is None else decode_pair(choice, self.game.n_actions))
        return said

    def does(self) -> list[int | None]:
        """Per word, the action learned for it (greedy); None while none has succeeded."""
        hearer = self.hearer
        return [learned_choice(*hearer.row(w)) for w in range(self.game.n_words)]
