"""The batched engine: many seeds of one game at once, as numpy arrays.

Per seed it makes exactly the choices of the scalar engine: the same rules (written over arrays),
the same counter-based uniforms, the same iteration order. Tested against the scalar engine.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from agents.brains import LEADER_INDEX, rule_for_robot
from agents.learners import TableState
from agents.randomness import WORLD, BatchedDecisionSource, Purpose
from schemas.settings import GameSettings
from world.convergence import batched_convergence_iteration

IntArray = npt.NDArray[np.int64]


@dataclass
class BatchedResult:
    seeds: IntArray
    # Shape (iterations, seeds) each; follower_actions (iterations, seeds, robots - 1).
    cues: npt.NDArray[np.int64]
    reinforcements: npt.NDArray[np.bool_]
    leader_actions: npt.NDArray[np.int64] | None
    words: npt.NDArray[np.int64] | None
    follower_actions: npt.NDArray[np.int64] | None
    convergence: IntArray
    relearning: IntArray | None


def play_batched(settings: GameSettings, seeds: IntArray, *, record: bool = False) -> BatchedResult:
    """Play `settings` once per seed (settings.seed is ignored)."""
    seeds = np.asarray(seeds, dtype=np.int64)
    batch = len(seeds)
    decisions = BatchedDecisionSource(seeds)
    cues_n, words_n, actions_n = settings.n_cues, settings.n_words, settings.n_actions
    followers_n = settings.robots - 1
    all_seeds = np.arange(batch)
    leader_rule = rule_for_robot(settings, LEADER_INDEX)
    follower_rules = [rule_for_robot(settings, f + 1) for f in range(followers_n)]
    leader = TableState.zeros(batch, rows=cues_n, choices=settings.leader_choices)
    followers = [TableState.zeros(batch, rows=words_n, choices=actions_n) for _ in follower_rules]
    word_map = None
    if settings.leader == "bound":
        draws = decisions.uniforms(LEADER_INDEX, 0, Purpose.WORD_MAP, words_n)
        word_map = np.argsort(draws, axis=1, kind="stable")[:, :actions_n]

    tasks = {
        task: np.array(task.appropriate, dtype=np.int64)
        for task in {settings.first_task, settings.task_at(settings.iterations)}
    }
    iterations = settings.iterations
    cues_log = np.zeros((iterations, batch), dtype=np.int64)
    reinforcement_log = np.zeros((iterations, batch), dtype=bool)
    leader_log = np.zeros((iterations if record else 0, batch), dtype=np.int64)
    word_log = np.zeros_like(leader_log)
    follower_log = np.zeros((iterations if record else 0, batch, followers_n), dtype=np.int64)
    leader_width = leader_rule.noise_width(settings.leader_choices)
    follower_width = [rule.noise_width(actions_n) for rule in follower_rules]
    follower_actions = np.empty((batch, followers_n), dtype=np.int64)

    for iteration in range(1, iterations + 1):
        appropriate = tasks[settings.task_at(iteration)]
        cue_draw = decisions.uniform(WORLD, iteration, Purpose.CUE)
        cue = np.minimum((cue_draw * cues_n).astype(np.int64), cues_n - 1)
        noise = decisions.uniforms(LEADER_INDEX, iteration, Purpose.CHOICE, leader_width)
        choice = leader_rule.choose(leader, (all_seeds, cue), noise)
        if word_map is None:
            leader_action, word = choice % actions_n, choice // actions_n
        else:
            leader_action, word = choice, word_map[all_seeds, choice]
        correct = leader_action == appropriate[cue, 0]
        for f, rule in enumerate(follower_rules):
            noise = decisions.uniforms(f + 1, iteration, Purpose.CHOICE, follower_width[f])
            action = rule.choose(followers[f], (all_seeds, word), noise)
            follower_actions[:, f] = action
            correct &= action == appropriate[cue, f + 1]
        reward = correct.astype(np.float64)
        leader_rule.update(leader, (all_seeds, cue), choice, reward)
        for f, rule in enumerate(follower_rules):
            rule.update(followers[f], (all_seeds, word), follower_actions[:, f], reward)
        cues_log[iteration - 1] = cue
        reinforcement_log[iteration - 1] = correct
        if record:
            leader_log[iteration - 1] = leader_action
            word_log[iteration - 1] = word
            follower_log[iteration - 1] = follower_actions

    change = settings.task_change_at
    first_end = change or iterations
    convergence = batched_convergence_iteration(
        reinforcement_log[:first_end], cues_log[:first_end], n_cues=cues_n
    )
    relearning = None
    if change is not None:
        relearning = batched_convergence_iteration(
            reinforcement_log[change:], cues_log[change:], n_cues=cues_n
        )
    return BatchedResult(
        seeds=seeds,
        cues=cues_log,
        reinforcements=reinforcement_log,
        leader_actions=leader_log if record else None,
        words=word_log if record else None,
        follower_actions=follower_log if record else None,
        convergence=convergence,
        relearning=relearning,
    )
