import json

import pytest
from pydantic import ValidationError

from schemas.export import SCHEMA_DIR, export, rendered_schemas
from schemas.messages import (
    ALL_MESSAGES,
    Action,
    RadioFrame,
    RadioStats,
    Reinforcement,
    RobotLcd,
    RunControl,
    SensorReading,
    Status,
    TableSnapshot,
    Turn,
    WorldState,
)
from schemas.settings import GameSettings

EXAMPLES = [
    Turn(
        run="r1",
        iteration=3,
        robot="leader",
        sensors=SensorReading(bump_front=True, encoder_left_m=0.1),
        cue=1,
        reinforcement_before=0,
    ),
    Action(run="r1", iteration=3, robot="leader", instance="abc", action=1, word=0),
    RadioFrame(run="r1", iteration=3, sender="leader", instance="abc", packets=(1, 15)),
    RadioStats(
        run="r1",
        iteration=3,
        robot="f1",
        sender="leader",
        packets_sent=2,
        packets_delivered=1,
        packets_dropped=1,
        packets_duplicated=0,
        packets_corrupted=0,
        packets_late=0,
        words_sent=1,
        words_heard=0,
        words_garbled=0,
        words_lost=1,
    ),
    Reinforcement(run="r1", iteration=3, reinforcement=1, missing=("f2",)),
    TableSnapshot(
        run="r1",
        iteration=3,
        robot="f1",
        role="follower",
        successes=((1.0, 0.0),),
        tries=((2.0, 1.0),),
    ),
    Status(run="r1", robot="f1", instance="abc", role="follower", pid=12, state="ready"),
    RobotLcd(run="r1", iteration=4, robot="f1", text="f1 hrd high>spin"),
    RunControl(run="r1", command="start", settings=GameSettings(robots=3), roster={"f1": "a"}),
    WorldState(
        run="r1",
        scenario="paper",
        robots=("leader", "f1"),
        iterations=(3,),
        cues=(1,),
        words=(0,),
        reinforcements=(0,),
        actions=((1, None),),
        heard=((None,),),
        poses=((1.0, 0.5, 0.1, 0.2, 0.3, 3.1),),
    ),
]


def test_every_message_kind_has_an_example():
    assert {type(m) for m in EXAMPLES} == set(ALL_MESSAGES)


@pytest.mark.parametrize("message", EXAMPLES, ids=lambda m: m.kind)
def test_round_trip_through_json(message):
    assert type(message).model_validate_json(message.model_dump_json()) == message


@pytest.mark.parametrize("message", EXAMPLES, ids=lambda m: m.kind)
def test_unknown_fields_are_rejected(message):
    document = json.loads(message.model_dump_json())
    document["surprise"] = 1
    with pytest.raises(ValidationError, match="Extra inputs are not permitted"):
        type(message).model_validate_json(json.dumps(document))


@pytest.mark.parametrize("message", EXAMPLES, ids=lambda m: m.kind)
def test_truncated_payloads_are_rejected(message):
    with pytest.raises(ValidationError):
        type(message).model_validate_json(message.model_dump_json()[:-3])


@pytest.mark.parametrize(
    ("payload", "problem"),
    [
        ({"iteration": "3"}, "Input should be a valid integer"),
        ({"iteration": 0}, "greater than or equal to 1"),
        ({"run": "r/1"}, "String should match pattern"),
        ({"schema_version": 2}, "Input should be 3"),
        ({"kind": "tick"}, "Input should be 'turn'"),
        ({"reinforcement_before": 2}, "less than or equal to 1"),
        ({"cue": -1}, "greater than or equal to 0"),
        ({"sensors": {"light_level": 0.5, "smell": 1.0}}, "Extra inputs are not permitted"),
    ],
)
def test_wrong_values_are_rejected(payload, problem):
    turn = {"run": "r1", "iteration": 1, "robot": "leader", "cue": 1, **payload}
    with pytest.raises(ValidationError, match=problem):
        Turn.model_validate_json(json.dumps(turn))


def test_nan_and_out_of_range_packets_are_rejected():
    with pytest.raises(ValidationError):
        Turn.model_validate_json(
            '{"run": "r1", "iteration": 1, "robot": "f1", "sensors": {"light_level": NaN}}'
        )
    with pytest.raises(ValidationError, match="less than or equal to 15"):
        RadioFrame(run="r1", iteration=1, sender="leader", instance="a", packets=(16,))


@pytest.mark.parametrize(
    ("change", "problem"),
    [
        ({"cues": (1, 0)}, "a row per iteration"),
        ({"actions": ((1,),)}, "an entry per robot"),
        ({"heard": ((None, 1),)}, "an entry per follower"),
        ({"poses": ((1.0, 0.5, 0.1),)}, "x, y and heading per robot"),
        ({"poses": ((1.0, 0.5, 0.1, 0.2, 0.3, float("nan")),)}, "finite number"),
    ],
)
def test_a_state_whose_columns_do_not_fit_is_rejected(change, problem):
    state = next(m for m in EXAMPLES if isinstance(m, WorldState))
    document = {**json.loads(state.model_dump_json()), **change}
    with pytest.raises(ValidationError, match=problem):
        WorldState.model_validate_json(json.dumps(document))


def test_messages_are_frozen():
    with pytest.raises(ValidationError):
        EXAMPLES[0].cue = 2


def test_checked_in_json_schemas_are_current():
    rendered = rendered_schemas()
    on_disk = {p.name: p.read_text() for p in SCHEMA_DIR.glob("*.schema.json")}
    assert on_disk == rendered, "run `talkbots schemas` and commit schemas/json/"


def test_exporting_removes_the_schemas_of_messages_that_are_gone(tmp_path):
    (tmp_path / "arena_moves.schema.json").write_text("{}")
    (tmp_path / "notes.txt").write_text("kept")
    written, removed = export(tmp_path)
    assert [p.name for p in removed] == ["arena_moves.schema.json"]
    assert {p.name for p in tmp_path.glob("*.schema.json")} == set(rendered_schemas())
    assert len(written) == len(rendered_schemas()) and (tmp_path / "notes.txt").exists()


def test_a_stop_acknowledging_a_name_that_is_no_robot_id_is_rejected():
    stop = {"run": "r1", "command": "stop", "last_iteration": 3, "acknowledged": ["f1", "f/2"]}
    with pytest.raises(ValidationError, match="String should match pattern"):
        RunControl.model_validate_json(json.dumps(stop))
