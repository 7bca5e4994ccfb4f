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
