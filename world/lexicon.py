"""The learned language, read off learner tables: what the leader says for each cue and what
each follower does for each utterance, with every choice the greedy one (no exploration).

A robot's tables are a list of (successes, tries) arrays: one for the holistic learners, the
verb table and the modifier table for the compositional one. The same functions serve the
in-process engine (the brains' arrays) and a distributed run (the robots' final snapshots).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from agents.brains import decode_pair, learned_choice
from agents.sensing import context_name
from schemas.messages import TableSnapshot
from schemas.settings import GameSettings

Table = tuple[np.ndarray, np.ndarray]


def snapshot_tables(snapshot: TableSnapshot) -> list[Table]:
    """A snapshot's rows, split back into the robot's tables."""
    sizes = snapshot.parts or (len(snapshot.successes),)
    tables, start = [], 0
    for size in sizes:
        rows = slice(start, start + size)
        tables.append((np.array(snapshot.successes[rows]), np.array(snapshot.tries[rows])))
        start += size
    return tables


def leader_says(
    settings: GameSettings, tables: Sequence[Table], word_map: tuple[int, ...] | None, cue: int
) -> tuple[int, int] | None:
    """(action, word) the leader has learned for a cue; None if it has learned nothing."""
    if settings.compositional:
        assert settings.composition is not None
        verbs, modifiers = settings.composition
        verb_cue, manner_cue = divmod(cue, modifiers)
        (verb_s, verb_t), (mod_s, mod_t) = tables
        verb_choice = learned_choice(verb_s[verb_cue], verb_t[verb_cue])
        mod_choice = learned_choice(mod_s[manner_cue], mod_t[manner_cue])
        if verb_choice is None or mod_choice is None:
            return None
        if word_map is None:
            motion, verb_word = decode_pair(verb_choice, verbs)
            manner, mod_word = decode_pair(mod_choice, modifiers)
        else:
            motion, verb_word = verb_choice, word_map[verb_choice]
            manner, mod_word = mod_choice, word_map[verbs + mod_choice]
        return motion * modifiers + manner, verb_word * modifiers + mod_word
    (successes, tries) = tables[0]
    choice = learned_choice(successes[cue], tries[cue])
    if choice is None:
        return None
    if word_map is None:
        return decode_pair(choice, settings.n_actions)
    return choice, word_map[choice]


def follower_does(
    settings: GameSettings, tables: Sequence[Table], word: int | None, context: int = 0
) -> int | None:
    """The action a follower has learned for an utterance (None: silence) in a context."""
    if settings.compositional:
        assert settings.composition is not None
        verbs, modifiers = settings.composition
        verb_word, mod_word = (verbs, modifiers) if word is None else divmod(word, modifiers)
        (verb_s, verb_t), (mod_s, mod_t) = tables
        motion = learned_choice(verb_s[verb_word], verb_t[verb_word])
        manner = learned_choice(mod_s[mod_word], mod_t[mod_word])
        return None if motion is None or manner is None else motion * modifiers + manner
    successes, tries = tables[0]
    row = settings.follower_row(word, context)
    return learned_choice(successes[row], tries[row])


def held_out_success(
    settings: GameSettings,
    *,
    leader: Sequence[Table],
    word_map: tuple[int, ...] | None,
    followers: Mapping[str, Sequence[Table]],
) -> float | None:
    """The share of held-out cues (never cued while learning) on which the greedy troupe does
    what the task asks: the leader composes an utterance and every follower understands it."""
    cues = settings.held_out_cues
    if not cues:
        return None
    task = settings.task_at(settings.iterations)
    solved = 0
    for cue in cues:
        said = leader_says(settings, leader, word_map, cue)
        if said is None:
            continue
        action, word = said
        actions = [action, *(follower_does(settings, t, word) for t in followers.values())]
        solved += actions == list(task.appropriate[cue])
    return solved / len(cues)


def _silence_tried(settings: GameSettings, tables: Sequence[Table], context: int) -> bool:
    if settings.compositional:
        return any(bool(np.any(tries[-1] > 0)) for _, tries in tables)
    return bool(np.any(tables[0][1][settings.follower_row(None, context)] > 0))


def lexicon_from_tables(
    settings: GameSettings,
    *,
    leader: Sequence[Table],
    word_map: tuple[int, ...] | None,
    followers: Mapping[str, Sequence[Table]],
) -> dict[str, Any]:
    """cue -> (action, word) for the leader, utterance -> action per follower, in words."""
    held = set(settings.held_out_cues)
    leader_rows: list[dict[str, Any]] = []
    for cue in range(settings.n_cues):
        said = leader_says(settings, leader, word_map, cue)
        entry: dict[str, Any] = {"cue": cue, "action": None, "word": None}
        if said is not None:
            entry["action"] = settings.action_label(said[0])
            entry["word"] = settings.word_label(said[1])
        if settings.composition is not None:
            entry["meaning"] = settings.action_label(cue)
        if cue in held:
            entry["held_out"] = True
        leader_rows.append(entry)
    follower_rows: dict[str, list[dict[str, Any]]] = {}
    for robot_id, tables in followers.items():
        rows = []
        for context in range(settings.contexts):
            for word in [*range(settings.n_words), None]:
                if word is None and not _silence_tried(settings, tables, context):
                    continue
                act = follower_does(settings, tables, word, context)
                row: dict[str, Any] = {
                    "word": "(silence)" if word is None else settings.word_label(word),
                    "action": None if act is None else settings.action_label(act),
                }
                if settings.contexts > 1:
                    row["context"] = context_name(context, contexts=settings.contexts)
                rows.append(row)
        follower_rows[robot_id] = rows
    document: dict[str, Any] = {"leader": leader_rows, "followers": follower_rows}
    generalised = held_out_success(settings, leader=leader, word_map=word_map, followers=followers)
    if generalised is not None:
        document["held_out_success"] = generalised
    return document
