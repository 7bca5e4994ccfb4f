"""deploy/experiments/halves.py: which robots are odd, and their CPU over the even ones'."""

import pytest

from deploy.experiments.halves import (
    follower_index,
    followers_by_index,
    main,
    odd_over_even,
    process_cpu_seconds,
    robot_index,
    robots_by_index,
)
from tests.unit.test_thread_times import PYTHON, fake_process, fake_run, fake_thread


def test_a_robots_index_comes_from_its_command_line():
    assert robot_index(f"{PYTHON} -m agents population-robot --run R --index 13 --settings s") == 13
    assert robot_index(f"{PYTHON} -m agents population-robot --run R --index") is None
    assert robot_index(f"{PYTHON} -m agents population-robot --index x") is None


def test_only_the_runs_robots_are_counted_with_their_indices(tmp_path):
    fake_run(tmp_path)
    fake_process(tmp_path, 15, 12, f"{PYTHON} -m agents population-robot --run R --index 7")
    assert robots_by_index(10, proc=tmp_path) == {13: 0, 15: 7}


def test_a_troupe_followers_number_comes_from_its_command_line():
    line = f"{PYTHON} -m agents --log-level INFO robot --id f13 --role follower --run R"
    assert follower_index(line) == 13
    assert follower_index(f"{PYTHON} -m agents robot --id leader --role leader --run R") is None
    assert follower_index(f"{PYTHON} -m agents robot --role follower --id") is None
    assert follower_index(f"{PYTHON} -m agents robot --id scout --role follower") is None


def test_only_the_troupes_followers_are_counted(tmp_path):
    fake_process(tmp_path, 10, 1, f"{PYTHON} talkbots run --robots 3")
    fake_process(tmp_path, 11, 10, f"{PYTHON} -m agents.starter robot")
    fake_process(tmp_path, 12, 11, f"{PYTHON} -m agents robot --id leader --role leader")
    fake_process(tmp_path, 13, 11, f"{PYTHON} -m agents robot --id f1 --role follower")
    fake_process(tmp_path, 14, 11, f"{PYTHON} -m agents robot --id f2 --role follower")
    fake_process(tmp_path, 20, 1, f"{PYTHON} -m agents robot --id f3 --role follower")
    assert followers_by_index(10, proc=tmp_path) == {13: 1, 14: 2}


def test_a_processs_cpu_is_all_its_threads(tmp_path, monkeypatch):
    monkeypatch.setattr("deploy.experiments.threads.TICKS_PER_SECOND", 100)
    fake_thread(tmp_path, 7, 7, "python", voluntary=0, forced=0, user=30, system=20)
    fake_thread(tmp_path, 7, 9, "rx-1", voluntary=0, forced=0, user=3, system=7)
    assert process_cpu_seconds(7, proc=tmp_path) == pytest.approx(0.6)
    assert process_cpu_seconds(8, proc=tmp_path) is None


def test_odd_over_even_counts_the_robots_read_both_times():
    indices = {1: 0, 2: 1, 3: 2, 4: 3, 5: 5}
    before = {1: 1.0, 2: 1.0, 3: 2.0, 4: 0.0, 5: 0.0}
    after = {1: 1.4, 2: 1.3, 3: 2.2, 4: 0.1}  # robot 5 ended in between: left out
    odd, even, ratio = odd_over_even(before, after, indices)
    assert (odd, even) == pytest.approx((0.2, 0.3))
    assert ratio == pytest.approx(2 / 3)
    with pytest.raises(ValueError, match="both parities"):
        odd_over_even(before, after, {1: 0, 3: 2})


def test_a_tree_that_is_not_talkbots_gets_one_line_and_exit_2(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr("sys.argv", ["halves", "--tree", str(tmp_path), "--runs", "1"])
    with pytest.raises(SystemExit) as exit_:
        main()
    assert exit_.value.code == 2
    assert capsys.readouterr().err.strip().endswith(f"--tree {tmp_path}: not a talkbots tree")
