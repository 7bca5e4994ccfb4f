"""deploy/experiments/threads.py: whose threads, and their CPU and switches a game."""

from deploy.experiments.threads import (
    ThreadTime,
    per_game,
    population_processes,
    role_of,
    thread_times,
)

PYTHON = "/venv/bin/python"


def test_roles_come_from_the_command_lines_and_the_launcher_has_none():
    robot = f"{PYTHON} -m agents --log-level INFO population-robot --run R --index 3 --settings s"
    arena = f"{PYTHON} -m world --log-level INFO arena --run R --arena 0 --settings s"
    assert role_of(robot) == "robot"
    assert role_of(arena) == "arena"
    assert role_of(f"{PYTHON} -m deploy.cli --log-level WARNING router --listen x") == "router"
    assert role_of(f"{PYTHON} -m bus.bare_population arena --endpoint e --index 1") == "arena"
    assert role_of(f"{PYTHON} -m bus.bare_population robot --endpoint e --index 1") == "robot"
    assert role_of(f"{PYTHON} talkbots population --robots 32 --arenas 4") is None
    assert role_of(f"{PYTHON} -m agents.starter population-robot") is None


def fake_thread(proc, pid, tid, name, *, voluntary, forced, user, system):
    folder = proc / str(pid) / "task" / str(tid)
    folder.mkdir(parents=True)
    (folder / "comm").write_text(name + "\n")
    (folder / "status").write_text(
        f"Name:\t{name}\nvoluntary_ctxt_switches:\t{voluntary}\n"
        f"nonvoluntary_ctxt_switches:\t{forced}\n"
    )
    # pid (comm) state, then fields 4.. of proc(5): utime and stime are the 14th and 15th.
    rest = ["S"] + ["0"] * 10 + [str(user), str(system)] + ["0"] * 5
    (folder / "stat").write_text(f"{tid} (a (b) c) " + " ".join(rest) + "\n")


def test_a_threads_switches_and_cpu_are_read_from_proc(tmp_path, monkeypatch):
    monkeypatch.setattr("deploy.experiments.threads.TICKS_PER_SECOND", 100)
    fake_thread(tmp_path, 7, 7, "python", voluntary=5, forced=2, user=30, system=20)
    fake_thread(tmp_path, 7, 9, "rx-1", voluntary=40, forced=1, user=3, system=7)
    threads = thread_times(7, proc=tmp_path)
    assert threads == {
        7: ThreadTime("python", voluntary=5, forced=2, cpu_seconds=0.5),
        9: ThreadTime("rx-1", voluntary=40, forced=1, cpu_seconds=0.1),
    }
    assert thread_times(8, proc=tmp_path) == {}


def test_a_game_costs_the_difference_over_the_games_summed_by_role_and_kind():
    before = {
        1: {10: ThreadTime("python", 10, 0, 1.0), 11: ThreadTime("rx-0", 0, 0, 0.0)},
        2: {20: ThreadTime("rx-3", 5, 5, 2.0)},
    }
    after = {
        1: {10: ThreadTime("python", 30, 4, 1.5), 11: ThreadTime("rx-0", 10, 2, 0.1)},
        2: {20: ThreadTime("rx-3", 15, 5, 2.1), 21: ThreadTime("python", 99, 99, 9.0)},
    }
    rows = per_game(before, after, {1: "robot", 2: "robot"}, games=100)
    assert rows[("robot", "python")] == (0.2, 0.04, 5000.0)  # the thread born in between: out
    voluntary, forced, cpu_us = rows[("robot", "rx-N")]
    assert (voluntary, forced) == (0.2, 0.02) and round(cpu_us) == 2000


def fake_process(proc, pid, parent, command_line):
    (proc / str(pid)).mkdir()
    (proc / str(pid) / "stat").write_text(f"{pid} (python) S {parent} 0 0\n")
    (proc / str(pid) / "cmdline").write_text(command_line.replace(" ", "\0") + "\0")


def fake_run(proc):
    """A launcher (10) with an arena, the robot starter and its robot r0, and a router; and
    a robot of another run, not its descendant (20)."""
    fake_process(proc, 10, 1, f"{PYTHON} talkbots population --arenas 4")
    fake_process(proc, 11, 10, f"{PYTHON} -m world arena --run R --arena 0")
    fake_process(proc, 12, 10, f"{PYTHON} -m agents.starter population-robot")
    fake_process(proc, 13, 12, f"{PYTHON} -m agents population-robot --run R --index 0")
    fake_process(proc, 14, 10, f"{PYTHON} -m deploy.cli router --listen x")
    fake_process(proc, 20, 1, f"{PYTHON} -m agents population-robot --run S --index 0")


def test_only_the_runs_own_robots_arenas_and_router_are_counted(tmp_path):
    fake_run(tmp_path)
    assert population_processes(10, proc=tmp_path) == {11: "arena", 13: "robot", 14: "router"}
