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
