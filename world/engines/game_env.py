"""The signalling game as a PettingZoo ParallelEnv, so outside reinforcement learners can play.

One iteration of the game takes two steps. In the first, the leader observes the cue and acts
with an (action, word) pair, encoded as action + A * word; the followers wait (their actions
are ignored). In the second, every follower observes the word its radio decoded (or silence)
and acts; everyone then receives the task-based reinforcement. The world, the cues and the
radio's faults are talkbots' own, seeded the same way, so a seed gives the same cues and the
same air as `talkbots run --in-process`.

Needs the optional extra: `pip install talkbots[pettingzoo]`.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv
from pettingzoo.utils import parallel_to_aec, wrappers

from agents.radio import RadioLink, say
from agents.randomness import DecisionSource
from agents.step import listen
from schemas.settings import GameSettings
from world.model import WorldModel, needs_physics

SPEAK, ACT = 0, 1


class SignallingGame(ParallelEnv):  # type: ignore[misc]
    metadata: ClassVar[dict[str, Any]] = {"name": "talkbots_signalling_v0", "render_modes": []}

    def __init__(self, **settings: Any) -> None:
        self.settings = GameSettings.model_validate(settings, strict=False)
        self.possible_agents = self.settings.robot_ids
        words, actions = self.settings.n_words, self.settings.n_actions
        self._observation_spaces = {
            agent: spaces.Discrete(self.settings.n_cues + 1 if agent == "leader" else words + 2)
            for agent in self.possible_agents
        }
        self._action_spaces = {
            agent: spaces.Discrete(actions * words if agent == "leader" else actions)
            for agent in self.possible_agents
        }
        self.agents: list[str] = []

    def observation_space(self, agent: str) -> spaces.Space[Any]:
        return self._observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space[Any]:
        return self._action_spaces[agent]

    # Observation codes: the cue (leader) or the word heard (followers); `waiting` is the last
    # value of each space, the silence code one before it for followers.
    def _waiting(self, agent: str) -> np.int64:
        return np.int64(int(self._observation_spaces[agent].n) - 1)

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.int64], dict[str, dict[str, Any]]]:
        # Without a seed, the game plays the seed it was made with.
        chosen = self.settings.seed if seed is None else seed
        settings = self.settings.model_copy(update={"seed": chosen})
        self.game = settings
        self.agents = list(self.possible_agents)
        self.world = WorldModel(settings, self.possible_agents, physics=needs_physics(settings))
        decisions = DecisionSource(settings.seed)
        self.links = [
            RadioLink(settings.radio.faults("leader", f), decisions, 0, i)
            for i, f in enumerate(self.possible_agents[1:], start=1)
        ]
        self.iteration, self.phase = 1, SPEAK
        self.cue, _ = self.world.begin(self.iteration)
        self.said: tuple[int, int] = (0, 0)
        observations = {a: self._waiting(a) for a in self.agents}
        observations["leader"] = np.int64(self.cue)
        return observations, {a: {} for a in self.agents}

    def step(
        self, actions: dict[str, Any]
    ) -> tuple[
        dict[str, np.int64], dict[str, float], dict[str, bool], dict[str, bool], dict[str, Any]
    ]:
        settings = self.game
        rewards = dict.fromkeys(self.agents, 0.0)
        if self.phase == SPEAK:
            choice = int(actions["leader"])
            self.said = (choice % settings.n_actions, choice // settings.n_actions)
            packets = say(settings, self.said[1])
            observations = {"leader": self._waiting("leader")}
            for agent, link in zip(self.possible_agents[1:], self.links, strict=True):
                # The followers' observation is the word alone: the env offers no context.
                hearing = listen(
                    link, settings, packets, iteration=self.iteration, light_level=None
                )
                heard = hearing.utterance
                observations[agent] = np.int64(settings.n_words if heard is None else heard)
            self.phase = ACT
            done = False
        else:
            chosen: dict[str, int | None] = {"leader": self.said[0]}
            chosen.update({a: int(actions[a]) for a in self.possible_agents[1:]})
            reward = float(self.world.conclude(self.iteration, self.cue, chosen))
            rewards = dict.fromkeys(self.agents, reward)
            done = self.iteration >= settings.iterations
            self.iteration += 1
            self.phase = SPEAK
            if not done:
                self.cue, _ = self.world.begin(self.iteration)
            observations = {a: self._waiting(a) for a in self.agents}
            observations["leader"] = np.int64(self.cue) if not done else self._waiting("leader")
        terminations = dict.fromkeys(self.agents, False)
        truncations = dict.fromkeys(self.agents, done)
        infos: dict[str, Any] = {a: {"iteration": self.iteration} for a in self.agents}
        if done:
            self.agents = []
        return observations, rewards, terminations, truncations, infos


def parallel_env(**settings: Any) -> SignallingGame:
    return SignallingGame(**settings)


def env(**settings: Any) -> Any:
    """The AEC version, through PettingZoo's standard wrapper."""
    game = parallel_to_aec(parallel_env(**settings))
    return wrappers.OrderEnforcingWrapper(game)
