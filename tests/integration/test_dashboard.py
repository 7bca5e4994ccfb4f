"""The dashboard's recording, read back with rerun's own dataframe API."""

import json
import subprocess

import numpy as np
import pytest

from tests.helpers import flags, run_troupe, talkbots

pytestmark = pytest.mark.integration


def read_recording(path, index="iteration"):
    import rerun as rr

    with rr.server.Server(host="127.0.0.1", datasets={"run": [str(path)]}) as server:
        dataset = server.client().get_dataset("run")
        return dataset.reader(index=index).to_arrow_table().to_pylist()


def replay(run_dir, path):
    """`talkbots dashboard --run-dir RUN_DIR --save PATH`: the recording's path."""
    argv = talkbots("dashboard", "--run-dir", str(run_dir), "--save", str(path))
    drawn = subprocess.run(argv, capture_output=True, text=True, timeout=120)
    assert drawn.returncode == 0, drawn.stderr
    return path


def logged(run_dir):
    """The world's log of the run, a dict per iteration."""
    return [json.loads(line) for line in (run_dir / "log.jsonl").read_text().splitlines()]


def assert_drawn_where_logged(shown, entry):
    """Every robot drawn (a recording's row) where the log has it after that iteration."""
    labels = shown["/arena/robots:Boxes2D:labels"]
    positions = dict(zip(labels, shown["/arena/robots:Points2D:positions"], strict=True))
    for robot_id, (x, y, _) in entry["poses"].items():
        assert positions[robot_id] == pytest.approx([x, y], abs=2e-4)


def merged_by(rows, index="iteration"):
    """Each index value's row, the columns of its chunks merged."""
    merged = {}
    for row in rows:
        merged.setdefault(row[index], {}).update({k: v for k, v in row.items() if v is not None})
    return merged


def last_values(rows, index="iteration"):
    """Every column's last value, over the whole recording."""
    last = {}
    for _, row in sorted(merged_by(rows, index).items()):
        last.update(row)
    return last


@pytest.mark.timeout(180)
def test_saved_recording_holds_the_worlds_positions_and_the_robots_final_tables(tmp_path):
    run = run_troupe(tmp_path, *flags(robots=3, words=2, seed=7, iterations=60, dashboard="save"))
    run_dir, summary = run.run_dir, run.summary
    assert {p["role"] for p in summary["processes"]} >= {"dashboard"}
    assert all(p["exit_code"] == 0 for p in summary["processes"])
    rows = read_recording(run_dir / "run.rrd")
    by_iteration = merged_by(rows)
    for entry in logged(run_dir):
        shown = by_iteration[entry["iteration"]]
        assert_drawn_where_logged(shown, entry)
        assert shown["/metrics/reinforcement:Scalars:scalars"] == [float(entry["reinforcement"])]
    last = last_values(rows)
    for robot_id, table in summary["tables"].items():
        for name in ("successes", "tries"):
            (tensor,) = last[f"/tables/{robot_id}/{name}:Tensor:data"]
            shape = tensor["shape"]
            shown = np.array(tensor["buffer"]).reshape(shape)
            assert shown.tolist() == table[name]
    texts = [t for row in rows for t in (row.get("/radio/log:TextLog:text") or [])]
    assert len(texts) == 60 and texts[0].startswith("it 1: cue ")


@pytest.mark.timeout(180)
def test_compositional_robots_show_a_verb_table_and_a_modifier_table(tmp_path):
    """Pair mode makes the two tables different widths; each is shown on its own."""
    flags = ("--scenario", "compositional", "--learner", "compositional", "--leader", "pair")
    run = run_troupe(tmp_path, *flags, "--seed", "3", "--iterations", "40", "--dashboard", "save")
    rows = read_recording(run.run_dir / "run.rrd")
    last = last_values(rows)
    verbs = 3
    for robot_id, table in run.summary["tables"].items():
        split = verbs if robot_id == "leader" else verbs + 1
        for part, expected in (
            ("verbs", table["tries"][:split]),
            ("modifiers", table["tries"][split:]),
        ):
            (tensor,) = last[f"/tables/{robot_id}/{part}/tries:Tensor:data"]
            shown = np.array(tensor["buffer"]).reshape(tensor["shape"])
            assert shown.tolist() == expected
    texts = [t for row in rows for t in (row.get("/radio/log:TextLog:text") or [])]
    assert any("quickly" in t or "slowly" in t for t in texts)


@pytest.mark.timeout(180)
def test_a_finished_runs_folder_draws_the_view_the_live_dashboard_saved(tmp_path):
    """`talkbots dashboard --run-dir`: the same entities as the live recording, every
    iteration's poses and status lines from the log, the final tables from the summary."""
    run = run_troupe(tmp_path, *flags(robots=3, words=2, seed=5, iterations=80, dashboard="save"))
    live = read_recording(run.run_dir / "run.rrd")
    replayed_path = replay(run.run_dir, tmp_path / "replayed.rrd")
    replayed = read_recording(replayed_path)
    columns = {k.split(":")[0] for row in replayed for k, v in row.items() if v is not None}
    live_columns = {k.split(":")[0] for row in live for k, v in row.items() if v is not None}
    assert live_columns - {"iteration", "log_tick", "log_time"} <= columns
    assert {f"/robots/{r}/lcd" for r in ("leader", "f1", "f2")} <= columns
    by_iteration = {
        row["iteration"]: row for row in replayed if row.get("/arena/robots:Boxes2D:labels")
    }
    lcd = {
        row["iteration"]: row["/robots/leader/lcd:TextLog:text"]
        for row in replayed
        if row.get("/robots/leader/lcd:TextLog:text")
    }
    for entry in logged(run.run_dir):
        assert_drawn_where_logged(by_iteration[entry["iteration"]], entry)
        sign = "+" if entry["reinforcement"] else "-"
        (line,) = lcd[entry["iteration"]]
        assert line.startswith(f"L c{entry['cue']} ") and line.endswith(sign)
    last = last_values(replayed)
    for robot_id, table in run.summary["tables"].items():
        (tensor,) = last[f"/tables/{robot_id}/tries:Tensor:data"]
        shown = np.array(tensor["buffer"]).reshape(tensor["shape"])
        assert shown.tolist() == table["tries"]


@pytest.mark.timeout(180)
@pytest.mark.parametrize("leader", ["bound", "pair"])
def test_a_finished_runs_leader_table_reads_as_the_live_one(tmp_path, leader):
    """The summary keeps no word map: the replay labels a bound leader's columns with the
    words the live leader had drawn, not as (action, word) pairs."""
    argv = flags(robots=2, words=3, seed=4, iterations=60, dashboard="save", leader=leader)
    run = run_troupe(tmp_path, *argv)
    replayed_path = replay(run.run_dir, tmp_path / "replayed.rrd")
    cells = "/tables/leader/cells:TextDocument:text"
    (live,) = last_values(read_recording(run.run_dir / "run.rrd"))[cells]
    (replayed,) = last_values(read_recording(replayed_path))[cells]
    assert replayed == live


def test_a_missing_run_folder_is_one_line_and_exit_2(tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    drawn = subprocess.run(
        talkbots("dashboard", "--run-dir", str(empty)), capture_output=True, text=True, timeout=60
    )
    assert drawn.returncode == 2
    assert drawn.stderr.strip().count("\n") == 0 and "settings.json" in drawn.stderr
