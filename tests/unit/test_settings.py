import pytest
from pydantic import ValidationError

from schemas.flags import describe as describe_validation_error
from schemas.learner_settings import LearnerSettings
from schemas.settings import GameSettings
from schemas.task import Task, load_task


def error_of(**fields) -> str:
    with pytest.raises(ValidationError) as caught:
        GameSettings(**fields)
    return describe_validation_error(caught.value)


def test_defaults_follow_the_paper():
    settings = GameSettings()
    assert (settings.robots, settings.cues, settings.words, settings.actions) == (2, 2, 2, 2)
    assert settings.first_task.appropriate == ((0, 0), (1, 1))


def test_words_default_to_cues_and_actions_to_at_least_two():
    settings = GameSettings(cues=5)
    assert (settings.words, settings.actions) == (5, 5)


def test_zero_robots_is_refused_naming_the_field():
    assert error_of(robots=0) == "robots: Input should be greater than or equal to 2"


def test_negative_z_is_refused():
    with pytest.raises(ValidationError) as caught:
        LearnerSettings(z=-1.0)
    assert describe_validation_error(caught.value) == "z: Input should be greater than 0"


def test_a_task_naming_a_missing_action_is_refused():
    task = Task(appropriate=((0, 5), (1, 1)))
    assert error_of(task=task) == (
        "task: cue 0 names action 5 for robot 1, but robots have 2 actions (0..1)"
    )


def test_huge_vocabulary_is_refused_for_memory():
    message = error_of(cues=2000, words=2000)
    assert message.startswith("words: the learner tables would need ")
    assert message.endswith(" GiB (limit 2 GiB)")


def test_bound_mode_needs_a_word_per_action():
    assert "bound mode" in error_of(leader="bound", cues=3, words=2)


def test_task_change_needs_both_flags():
    assert error_of(task_change_at=10) == (
        "task_change_at: give both --task-change-at and --new-task"
    )


def test_task_file_with_names(tmp_path):
    path = tmp_path / "divergent.toml"
    path.write_text('appropriate = [["spin", "straight"], ["straight", "spin"]]\n')
    assert load_task(path).appropriate == ((0, 1), (1, 0))


def test_task_file_with_an_unknown_action(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('appropriate = [["spin", "fly"]]\n')
    with pytest.raises(ValueError, match=r"cue 0: unknown action 'fly' \(known: spin, straight,"):
        load_task(path)


def test_task_file_that_is_not_toml(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("appropriate = [[\n")
    with pytest.raises(ValueError, match="not valid TOML"):
        load_task(path)


def test_settings_round_trip_through_json():
    settings = GameSettings(robots=3, words=4, leader="bound", seed=9)
    assert GameSettings.model_validate_json(settings.model_dump_json()) == settings


@pytest.mark.parametrize(
    ("roster", "says"),
    [
        (("boss",), "1 ids for 2 robots"),
        (("boss", "boss"), "distinct"),
        (("boss", "world"), "world"),
    ],
)
def test_a_roster_that_does_not_fit_the_troupe_is_refused(roster, says):
    with pytest.raises(ValidationError, match=says):
        GameSettings(robots=2, roster=roster)


def test_a_roster_names_the_robots_by_index():
    settings = GameSettings(robots=3, roster=("boss", "ann", "bob"))
    assert settings.robot_ids == ["boss", "ann", "bob"] and settings.leader_id == "boss"
    assert GameSettings(robots=3).robot_ids == ["leader", "f1", "f2"]
