import signal
import subprocess
import sys

import numpy as np
import pytest

from agents.checkpoint import (
    FIELDS,
    CheckpointWriter,
    checkpoint_path,
    load_checkpoint,
    remove_orphans,
    save_checkpoint,
)
from agents.learners import TableState
from tests.helpers import wait_until


def table(seed: int) -> TableState:
    rng = np.random.default_rng(seed)
    state = TableState.zeros(rows=3, choices=4)
    state.successes[:] = rng.integers(0, 5, (3, 4))
    state.tries[:] = state.successes + rng.integers(0, 5, (3, 4))
    state.current[:] = rng.integers(0, 4, 3)
    state.phase[:] = rng.integers(0, 3, 3)
    state.visited[:] = rng.random((3, 4)) < 0.5
    state.succeeded_at[:] = rng.integers(0, 100, 3)
    state.broken_at[:] = rng.integers(0, 100, 3)
    return state


def test_a_checkpoint_round_trips(tmp_path):
    path = checkpoint_path(tmp_path, "f1")
    state = table(1)
    save_checkpoint(path, learned_through=42, state=state)
    loaded = load_checkpoint(path)
    assert loaded is not None and loaded.learned_through == 42
    for name in FIELDS:
        assert np.array_equal(getattr(loaded.state, name), getattr(state, name))
        assert getattr(loaded.state, name).dtype == getattr(state, name).dtype


def test_a_checkpoint_of_an_older_robot_takes_the_newer_fields_as_zeros(tmp_path):
    path = checkpoint_path(tmp_path, "f1")
    state = table(2)
    old = {"learned_through": np.array(7), "tables": np.array(1)}
    old |= {f"{name}_0": getattr(state, name) for name in ("successes", "tries", "current")}
    old |= {"strikes_0": state.strikes}
    old |= {"counter_names": np.array([], dtype=np.str_), "counter_values": np.array([])}
    np.savez(path, **old)
    loaded = load_checkpoint(path)
    assert loaded is not None and np.array_equal(loaded.state.tries, state.tries)
    assert not loaded.state.visited.any() and not loaded.state.phase.any()


def test_no_checkpoint_is_none(tmp_path):
    assert load_checkpoint(checkpoint_path(tmp_path, "f1")) is None


def test_orphaned_temporary_files_are_removed(tmp_path):
    (tmp_path / ".f1.npz.123.tmp").write_bytes(b"half a file")
    save_checkpoint(checkpoint_path(tmp_path, "f1"), learned_through=1, state=table(0))
    assert [p.name for p in remove_orphans(tmp_path)] == [".f1.npz.123.tmp"]
    assert [p.name for p in tmp_path.iterdir()] == ["f1.npz"]


@pytest.mark.timeout(30)
def test_the_writer_saves_what_was_submitted_not_what_the_table_became(tmp_path):
    writer = CheckpointWriter()
    path = checkpoint_path(tmp_path, "f1")
    state = table(2)
    expected = state.tries.copy()
    writer.submit(path, learned_through=7, states=(state,), counters={"updates": 7})
    state.tries[:] = -1  # the table learns on while the writer writes
    assert writer.flush(10.0)
    loaded = load_checkpoint(checkpoint_path(tmp_path, "f1"))
    assert loaded is not None and loaded.learned_through == 7
    assert np.array_equal(loaded.state.tries, expected) and loaded.counters == {"updates": 7}
    for iteration in range(8, 40):
        writer.submit(path, learned_through=iteration, states=(state,), counters={})
    assert writer.flush(10.0)
    loaded = load_checkpoint(checkpoint_path(tmp_path, "f1"))
    assert loaded is not None and loaded.learned_through == 39  # the newest always lands
    assert 2 <= writer.written <= 33 and writer.failed == 0


@pytest.mark.timeout(30)
def test_a_checkpoint_that_cannot_be_written_is_counted_and_the_writer_goes_on(tmp_path):
    writer = CheckpointWriter()
    writer.submit(
        tmp_path / "no-such-folder" / "f1.npz", learned_through=1, states=(table(0),), counters={}
    )
    assert writer.flush(10.0)
    assert writer.failed == 1 and writer.written == 0
    writer.submit(
        checkpoint_path(tmp_path, "f1"), learned_through=2, states=(table(0),), counters={}
    )
    assert writer.flush(10.0) and writer.written == 1


WRITER = """
import sys
from pathlib import Path
import numpy as np
from agents.checkpoint import save_checkpoint
from agents.learners import TableState
path = Path(sys.argv[1])
state = TableState.zeros(rows=200, choices=200)
iteration = 0
while True:
    iteration += 1
    state.tries[:] = iteration
    save_checkpoint(path, learned_through=iteration, state=state)
    if iteration == 3:
        print("writing", flush=True)
"""


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_a_writer_killed_at_any_moment_leaves_a_readable_checkpoint(tmp_path):
    path = checkpoint_path(tmp_path, "leader")
    for _ in range(20):
        writer = subprocess.Popen(
            [sys.executable, "-c", WRITER, str(path)], stdout=subprocess.PIPE, text=True
        )
        assert writer.stdout is not None
        assert writer.stdout.readline().strip() == "writing"
        before = load_checkpoint(path)
        assert before is not None
        wait_until(
            lambda b=before: (
                (c := load_checkpoint(path)) is not None and c.learned_through > b.learned_through
            ),
            timeout_secs=30,
            what="the writer to move on",
        )
        writer.send_signal(signal.SIGKILL)
        writer.wait(timeout=30)
        loaded = load_checkpoint(path)
        assert loaded is not None
        assert np.all(loaded.state.tries == loaded.learned_through)
        remove_orphans(tmp_path)
