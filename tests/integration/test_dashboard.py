"""The dashboard's recording, read back with rerun's own dataframe API."""

import json

import numpy as np
import pytest

from tests.helpers import flags, run_troupe

pytestmark = pytest.mark.integration


def read_recording(path):
    import rerun as rr

    with rr.server.Server(host="127.0.0.1", datasets={"run": [str(path)]}) as server:
        dataset = server.client().get_dataset("run")
        return dataset.reader(index="iteration").to_arrow_table().to_pylist()


@pytest.mark.timeout(180)
def test_saved_recording_holds_the_worlds_positions_and_the_robots_final_tables(tmp_path):
    run = run_troupe(tmp_path, *flags(robots=3, words=2, seed=7, iterations=60, dashboard="save"))
    run_dir, summary = run.run_dir, run.summary
    assert {p["role"] for p in summary["processes"]} >= {"dashboard"}
    assert all(p["exit_code"] == 0 for p in summary["processes"])
    rows = read_recording(run_dir / "run.rrd")
    by_iteration = {}
    for row in rows:
        by_iteration.setdefault(row["iteration"], {}).update(
            {k: v for k, v in row.items() if v is not None}
        )
    logged = [json.loads(line) for line in (run_dir / "log.jsonl").read_text().splitlines()]
    for entry in logged:
        shown = by_iteration[entry["iteration"]]
        labels = shown["/arena/robots:Boxes2D:labels"]
        positions = dict(zip(labels, shown["/arena/robots:Points2D:positions"], strict=True))
        for robot_id, (x, y, _) in entry["poses"].items():
            assert positions[robot_id] == pytest.approx([x, y], abs=2e-4)
        assert shown["/metrics/reinforcement:Scalars:scalars"] == [float(entry["reinforcement"])]
    last = {}
    for iteration in sorted(by_iteration):
        last.update(by_iteration[iteration])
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
    last = {}
    for row in sorted(rows, key=lambda r: r["iteration"]):
        last.update({k: v for k, v in row.items() if v is not None})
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
