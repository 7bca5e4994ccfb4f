import json
import os
import signal

import pytest

from deploy.launch import LineCounter, Supervisor
from schemas.processes import PEER_MESH_MAX_ROBOTS, TroupeOptions


def test_the_progress_counter_reads_only_what_was_added_and_only_whole_lines(tmp_path):
    log = tmp_path / "log.jsonl"
    counter = LineCounter(log)
    assert counter.count() == 0  # no log yet
    log.write_text('{"iteration": 1}\n{"iteration": 2}\n{"itera')
    assert counter.count() == 2
    offset = counter.offset
    with log.open("a") as file:
        file.write('tion": 3}\n')
    assert counter.count() == 3 and counter.offset > offset
    log.write_text('{"iteration": 1}\n')  # cut shorter: counted afresh
    assert counter.count() == 1


@pytest.mark.timeout(10)
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
def test_an_ending_signal_inside_is_caught_as_an_event_and_the_old_handler_comes_back(
    tmp_path, signum
):
    before = signal.getsignal(signum)
    with Supervisor(tmp_path, who="test") as supervisor:
        os.kill(os.getpid(), signum)
        assert supervisor.interrupted.wait(5.0)
    assert signal.getsignal(signum) is before
    ended = json.loads((tmp_path / "ended-test.json").read_text())
    assert (ended["how"], ended["signal"]) == ("signal", signal.Signals(signum).name)


def test_the_default_topology_meshes_small_troupes_and_routes_large_ones():
    default = TroupeOptions()
    assert not default.through_router(PEER_MESH_MAX_ROBOTS)
    assert default.through_router(PEER_MESH_MAX_ROBOTS + 1)
    assert not TroupeOptions(topology="peer").through_router(64)
    assert TroupeOptions(topology="router").through_router(2)


@pytest.mark.timeout(20)
@pytest.mark.parametrize(("codes", "played"), [((0, 0), True), ((0, 1), False), ((), False)])
def test_a_share_played_its_run_only_if_every_process_but_the_router_ended_with_0(
    tmp_path, codes, played
):
    import subprocess
    import sys

    from deploy.launch.children import Child
    from deploy.launch.plan import share_played

    def child(name: str, role: str, code: int) -> Child:
        process = subprocess.Popen([sys.executable, "-c", f"raise SystemExit({code})"])
        process.wait(timeout=15)
        return Child(name, role, None, process, tmp_path / f"{name}.log")

    supervisor = Supervisor(tmp_path, who="test")
    supervisor.children = [child("router", "router", 1)]
    supervisor.children += [child(f"f{i}", "follower", c) for i, c in enumerate(codes)]
    assert share_played(supervisor) is played
