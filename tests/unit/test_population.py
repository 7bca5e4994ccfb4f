"""A population's rules, measures and in-process engine."""

import json

import pytest

from agents.randomness import DecisionSource
from schemas.population import PopulationSettings
from schemas.task import Task
from tests.helpers import invoke
from world.engines.population import play_population
from world.population import (
    convergence_round,
    dialects,
    first_arenas,
    games_of_round,
    lexicon_of,
    moves_after_round,
    pair_success,
)

PAPER = Task.uniform(cues=2, robots=2)


def test_robots_are_dealt_round_the_arenas():
    assert first_arenas(7, 3) == [0, 1, 2, 0, 1, 2, 0]


@pytest.mark.parametrize("members, size", [(list(range(9)), 2), ([1, 4, 6, 7, 9], 3)])
def test_a_round_cuts_an_arena_into_games_each_robot_in_one_at_most(members, size):
    decisions = DecisionSource(3)
    for round_ in range(1, 30):
        games = games_of_round(decisions, round_, members, size)
        playing = [robot for game in games for robot in game]
        assert all(len(game) == size for game in games)
        assert len(playing) == len(set(playing)) == len(members) // size * size
        assert set(playing) <= set(members)
    speakers = {games_of_round(decisions, r, members, size)[0][0] for r in range(1, 30)}
    assert len(speakers) > 1  # the order is drawn anew each round


def test_robots_move_to_another_arena_as_often_as_the_chance_says():
    decisions = DecisionSource(1)
    arena_of = first_arenas(400, 4)
    assert moves_after_round(decisions, 1, arena_of, 4, 0.0) == []
    assert moves_after_round(decisions, 1, arena_of, 1, 1.0) == []
    everyone = moves_after_round(decisions, 1, arena_of, 4, 1.0)
    assert [robot for robot, _, _ in everyone] == list(range(400))
    assert all(0 <= to < 4 and to != here == arena_of[robot] for robot, here, to in everyone)
    assert {to for _, _, to in everyone} == {0, 1, 2, 3}
    some = moves_after_round(decisions, 1, arena_of, 4, 0.1)
    assert 20 <= len(some) <= 60


def test_all_pairs_success_counts_every_ordered_pair_and_cue():
    agreed = [(0, 1), (1, 0)]  # cue 0: action 0 said w1; cue 1: action 1 said w0
    hears = [1, 0]  # w0 -> action 1, w1 -> action 0
    says, does = [agreed] * 3, [hears] * 3
    assert pair_success(PAPER, says, does, [0, 1, 2]) == 1.0
    # Robot 2 speaks another language and understands it: it fails with both others as
    # speaker and as hearer, for both cues: of 3 x 2 pairs x 2 cues, 8 fail.
    says[2], does[2] = [(0, 0), (1, 1)], [0, 1]
    assert pair_success(PAPER, says, does, [0, 1, 2]) == pytest.approx(4 / 12)
    assert pair_success(PAPER, says, does, [0, 1]) == 1.0
    assert pair_success(PAPER, says, does, [2]) == 1.0  # no pair
    says[0] = [None, (1, 0)]  # robot 0 has learned nothing for cue 0
    assert pair_success(PAPER, says, does, [0, 1]) == pytest.approx(3 / 4)


def test_dialects_are_the_complete_maps_spoken():
    says = [[(0, 1), (1, 0)], [(0, 1), (1, 0)], [(1, 0), (0, 1)], [None, (1, 0)]]
    assert lexicon_of(says[3]) is None
    spoken, unsettled = dialects(says, range(4))
    assert spoken == {(1, 0): 2, (0, 1): 1}
    assert unsettled == 1


def test_convergence_is_the_round_from_which_success_stays_one():
    assert convergence_round([0.5, 1.0, 0.9, 1.0, 1.0]) == 4
    assert convergence_round([1.0, 1.0]) == 1
    assert convergence_round([1.0, 0.5]) is None
    assert convergence_round([]) is None


def test_same_seed_same_population():
    settings = PopulationSettings(robots=9, arenas=2, migration=0.1, rounds=60, seed=4)
    first, again = play_population(settings), play_population(settings)
    assert [r.as_json() for r in first.records] == [r.as_json() for r in again.records]
    other = play_population(settings.model_copy(update={"seed": 5}))
    assert [r.as_json() for r in first.records] != [r.as_json() for r in other.records]


def test_every_robot_plays_at_most_once_a_round_where_it_is():
    settings = PopulationSettings(robots=11, arenas=3, migration=0.2, rounds=40, seed=2)
    arena_of = first_arenas(11, 3)
    for record in play_population(settings).records:
        players = [r for game in record.games for r in (game.speaker, *game.hearers)]
        assert len(players) == len(set(players))
        assert all(arena_of[game.speaker] == game.arena for game in record.games)
        for robot, here, to in record.migrations:
            assert arena_of[robot] == here != to
            arena_of[robot] = to


def test_a_population_without_migration_keeps_its_arenas_apart():
    settings = PopulationSettings(robots=16, arenas=4, rounds=400, seed=1)
    result = play_population(settings)
    assert all(not record.migrations for record in result.records)
    arena_of = first_arenas(16, 4)
    assert all(arena_of[g.speaker] == g.arena for r in result.records for g in r.games)
    summary = result.summary()
    # Each arena agrees on a language of its own; not all chose the same one.
    assert summary.communicative_success_by_arena == (1.0, 1.0, 1.0, 1.0)
    assert all(round_ is not None for round_ in summary.convergence_round_by_arena)
    assert summary.dialects == 2 and summary.convergence_round is None


def test_migration_mixes_the_dialects_into_one_language():
    settings = PopulationSettings(robots=16, arenas=4, migration=0.05, rounds=400, seed=1)
    summary = play_population(settings).summary()
    assert summary.dialects == 1 and summary.communicative_success == 1.0
    assert summary.convergence_round is not None
    assert summary.lexicons[0][1] == 16


def test_the_command_prints_the_arenas_and_writes_the_records(tmp_path):
    path = tmp_path / "population.json"
    result = invoke(
        "population",
        "--robots",
        "8",
        "--arenas",
        "2",
        "--rounds",
        "50",
        "--in-process",
        "--json",
        str(path),
    )
    assert result.exit_code == 0, result.output
    assert "8 robots in 2 arenas" in result.output
    document = json.loads(path.read_text())
    assert len(document["rounds"]) == 50
    for key in (
        "rounds",
        "games",
        "game_iterations_per_second",
        "communicative_success",
        "dialects",
        "convergence_round",
        "outcome",
    ):
        assert key in document["summary"]


@pytest.mark.parametrize(
    "argv, says",
    [
        (["--robots", "3", "--game-size", "4"], "game_size: a game of 4 robots"),
        (["--robots", "3", "--arenas", "4"], "arenas: 4 arenas for 3 robots"),
        (["--migration", "1.5"], "migration:"),
        (["--migration", "-0.1"], "migration:"),
        (["--game-size", "3", "--task", "TASK"], "task: cue 0 lists 2 robots, the game has 3"),
    ],
)
def test_bad_population_flags_get_one_line_and_exit_2(tmp_path, argv, says):
    task = tmp_path / "task.toml"
    task.write_text("appropriate = [[0, 0], [1, 1]]\n")
    argv = [str(task) if a == "TASK" else a for a in argv]
    result = invoke("population", *argv, "--in-process")
    assert result.exit_code == 2
    assert says in result.output
    assert len(result.output.strip().splitlines()) == 1
