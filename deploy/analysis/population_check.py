"""`talkbots check runs/<id>` of a population run, from its arenas' logs and the robots' final
tables:

- every arena logged every round 1..R once, and no robot played two games in one round;
- every game was played where its players were (the moves logged say where each robot is);
- each game's reinforcement is what the task says of the actions logged (a missing one wrong);
- every robot an arena held stood on its floor as each round began (a pose for each);
- learning the logged games again gives every robot's final tables: tries = updates.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from deploy.analysis.check import Audit
from schemas.population import GameRecord, PopulationSettings
from world.arena_bodies import floor_size
from world.engines.population import arena_rounds, replayed
from world.population import first_arenas
from world.task import task_reinforcement


def is_population_run(run_dir: Path) -> bool:
    return (run_dir / "population.json").exists()


def audit_population(run_dir: Path) -> Audit:
    settings = PopulationSettings.model_validate_json((run_dir / "population.json").read_bytes())
    rounds = arena_rounds(run_dir, settings)
    audit = Audit()
    numbered = [sorted(int(line["round"]) for line in lines) for lines in rounds]
    expected = [[r] * settings.arenas for r in range(1, len(rounds) + 1)]
    audit.expect(
        numbered == expected and len(rounds) == settings.rounds,
        f"every arena logged every round 1..{settings.rounds} once",
        f"{len(rounds)} rounds logged by every arena",
    )
    task = settings.game.first_task
    arena_of = first_arenas(settings.robots, settings.arenas)
    twice = misplaced = wrong = off_floor = 0
    width_m, height_m = floor_size(settings.robots)
    for lines in rounds:
        games = [
            GameRecord.model_validate(g, strict=False) for line in lines for g in line["games"]
        ]
        players = [robot for game in games for robot in (game.speaker, *game.hearers)]
        twice += len(players) - len(set(players))
        misplaced += sum(arena_of[r] != g.arena for g in games for r in (g.speaker, *g.hearers))
        for game in games:
            chosen = [None if a < 0 else a for a in (game.action, *game.hearer_actions)]
            wrong += task_reinforcement(task, game.cue, chosen) != game.reinforcement
        for line in lines:
            poses = line.get("poses", [])
            off_floor += abs(len(line["members"]) - len(poses))
            off_floor += sum(not (0 < x < width_m and 0 < y < height_m) for x, y, _ in poses)
            for robot, here, to in line["migrations"]:
                misplaced += arena_of[robot] != here
                arena_of[robot] = to
    audit.expect(twice == 0, "no robot played two games in a round", f"{twice} did")
    audit.expect(misplaced == 0, "every game played where its players were", f"{misplaced} not")
    audit.expect(wrong == 0, "reinforcement as the task says", f"{wrong} games differ")
    audit.expect(
        off_floor == 0, "every robot held stood on its arena's floor", f"{off_floor} did not"
    )
    _tables(audit, run_dir, settings, rounds)
    return audit


def _tables(
    audit: Audit, run_dir: Path, settings: PopulationSettings, rounds: list[list[dict[str, Any]]]
) -> None:
    path = run_dir / "tables.json"
    if not path.exists():
        audit.skipped.append("the robots' final tables (no tables.json)")
        return
    tables = json.loads(path.read_text())
    brains = replayed(settings, rounds).population.brains
    differing = [
        robot
        for robot, brain in enumerate(brains)
        if str(robot) not in tables
        or not np.array_equal(brain.speaker.tries, tables[str(robot)]["speaker_tries"])
        or not np.array_equal(brain.hearer.tries, tables[str(robot)]["hearer_tries"])
        or not np.array_equal(brain.speaker.successes, tables[str(robot)]["speaker_successes"])
        or not np.array_equal(brain.hearer.successes, tables[str(robot)]["hearer_successes"])
    ]
    audit.expect(
        not differing,
        f"every robot's final tables are its logged games learned again ({len(tables)} robots)",
        f"robots {differing[:10]} differ or are missing",
    )
