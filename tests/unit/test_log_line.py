"""The world writes its log line in one serializer call (`LogEntry.line_of`): the text must be
the model's own (`LogEntry.of(values).line()`), which every reader of log.jsonl parses."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from schemas.runfiles import IterationRecord, LogEntry, entry_values
from schemas.task import Task

small = st.integers(min_value=-1, max_value=20)
coordinate = st.floats(min_value=-10.0, max_value=10.0, allow_nan=False)
robot_ids = st.lists(st.sampled_from(["leader", "f1", "f2", "f10"]), unique=True, max_size=4)


@st.composite
def log_lines(draw: st.DrawFn) -> dict:
    followers = draw(st.integers(min_value=0, max_value=3))
    record = IterationRecord(
        draw(st.integers(min_value=1, max_value=10**6)),
        draw(small),
        draw(small),
        draw(small),
        tuple(draw(small) for _ in range(followers)),
        draw(st.integers(min_value=0, max_value=1)),
        tuple(draw(st.one_of(st.none(), small)) for _ in range(followers)),
    )
    poses = {r: (draw(coordinate), draw(coordinate), draw(coordinate)) for r in draw(robot_ids)}
    override = draw(st.one_of(st.none(), st.just(Task.uniform(cues=2, robots=followers + 1))))
    return {
        "record": record,
        "missing": tuple(draw(robot_ids)),
        "at": draw(st.floats(min_value=0.0, max_value=2e9, allow_nan=False)),
        "poses": poses,
        "task_override": override,
    }


@pytest.mark.timeout(60)
@settings(max_examples=300, deadline=None)
@given(log_lines())
def test_the_line_written_in_one_call_is_the_models_own(line):
    values = entry_values(line.pop("record"), **line)
    assert LogEntry.line_of(values) == LogEntry.of(values).line()
