import pytest

from deploy.launch import LineCounter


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
def test_a_ctrl_c_inside_is_caught_as_an_event_and_the_old_handler_comes_back():
    import os
    import signal

    from deploy.launch import ctrl_c_caught

    before = signal.getsignal(signal.SIGINT)
    with ctrl_c_caught() as caught:
        os.kill(os.getpid(), signal.SIGINT)
        assert caught.wait(5.0)
    assert signal.getsignal(signal.SIGINT) is before
