"""The dashboard's view without a viewer: what it sends is bounded, its labels read, the
robots' status lines, the tables as text and the lexicon's timeline."""

from collections import Counter

import pytest

from agents.brains import LeaderDecision
from agents.telemetry import lcd_line
from bus import keys
from bus.fake import FakeNetwork
from deploy.watch import arena_view
from deploy.watch import dashboard as dashboard_module
from deploy.watch.dashboard import Dashboard
from deploy.watch.iteration_view import IterationView, RobotPose
from deploy.watch.lexicon_view import (
    CONVERGED_COLOUR,
    TASK_CHANGE_COLOUR,
    LexiconTimeline,
    TimelineRow,
    radio_line,
)
from deploy.watch.tables import table_markdown
from schemas.messages import RobotLcd, TableSnapshot
from schemas.settings import GameSettings
from schemas.task import Task
from tests.unit.test_nodes_on_fake_bus import RUN, build


class CountingRecording:
    """Stands in for a rerun RecordingStream: counts the messages sent per entity."""

    def __init__(self) -> None:
        self.sent: Counter[str] = Counter()
        self.rows: Counter[str] = Counter()
        self.logged: dict[str, list[object]] = {}

    def log(self, path: str, *parts: object, static: bool = False) -> None:
        self.sent[path] += 1
        self.rows[path] += 1
        self.logged.setdefault(path, []).append(parts)

    def send_columns(self, path: str, *, indexes: list, columns: object) -> None:
        self.sent[path] += 1
        self.rows[path] += len(indexes[0].as_arrow_array())

    def set_time(self, timeline: str, *, sequence: int) -> None:
        pass


def view(iteration: int, settings: GameSettings, *, cue: int = 0, word: int = 0) -> IterationView:
    ids = settings.robot_ids
    return IterationView(
        iteration=iteration,
        cue=cue,
        actions=dict.fromkeys(ids, cue),
        word=word,
        heard=dict.fromkeys(ids[1:], word),
        reinforcement=1,
        poses={r: RobotPose(1.0, 1.0, 0.0) for r in ids},
    )


@pytest.mark.parametrize("full_detail", [False, True])
def test_a_live_viewer_gets_one_pose_a_frame_and_a_file_gets_every_iteration(full_detail):
    settings = GameSettings(robots=3, words=2, seed=1)
    recording = CountingRecording()
    dashboard = Dashboard(run=RUN, settings=settings, recording=recording, full_detail=full_detail)
    for iteration in range(1, 1001):
        dashboard.observe(view(iteration, settings, cue=iteration % 2, word=iteration % 2))
    for robot_id in settings.robot_ids:
        dashboard.on_lcd(RobotLcd(run=RUN, iteration=1000, robot=robot_id, text="x"))
    dashboard.flush()
    # A file: every iteration's robots (in one batch of columns, and the trails once).
    assert recording.rows["arena/robots"] == (1001 if full_detail else 1)
    # However many iterations came, a live frame is a handful of messages.
    if not full_detail:
        assert sum(recording.sent.values()) <= 16, recording.sent
    if full_detail:
        assert all(recording.sent[f"robots/{r}/lcd"] == 1 for r in settings.robot_ids)
    else:  # every robot's newest line, in one message
        assert recording.sent["robots/lcd"] == 1 and recording.rows["robots/lcd"] == 3
    assert recording.sent["lexicon"] == 1 and recording.sent["status"] == 1


class Clock:
    def __init__(self) -> None:
        self.now = 1000.0

    def __call__(self) -> float:
        return self.now


@pytest.mark.parametrize("robots", [3, 32])
def test_a_live_viewer_gets_a_few_messages_a_second(monkeypatch, robots):
    """A viewer takes in 10 ms of messages a frame it draws, and draws about one frame a
    second in software: what a live run sends it is bounded in messages a second, however
    many robots send tables and LCD lines, and however fast the run plays (before this bound,
    12 a second at 3 robots and 24 at 32)."""
    clock = Clock()
    monkeypatch.setattr(dashboard_module.time, "monotonic", clock)
    settings = GameSettings(robots=robots, words=2, seed=1)
    recording = CountingRecording()
    dashboard = Dashboard(run=RUN, settings=settings, recording=recording)
    at_start = sum(recording.sent.values())  # the arena, drawn once
    seconds, iteration = 40, 0
    for _ in range(int(seconds / dashboard_module.FRAME_SECS)):
        for _ in range(200):
            iteration += 1
            dashboard.observe(view(iteration, settings, cue=iteration % 2, word=iteration % 2))
        for robot_id in settings.robot_ids:
            dashboard.on_lcd(RobotLcd(run=RUN, iteration=iteration, robot=robot_id, text="x"))
            dashboard.on_table(table(settings, robot_id, iteration))
        dashboard.poll()
        clock.now += dashboard_module.FRAME_SECS
    per_second = (sum(recording.sent.values()) - at_start) / seconds
    assert per_second <= 4, recording.sent
    # Every robot's table and line is shown in turn, none starved by the others.
    assert {r for r in settings.robot_ids if recording.sent[f"tables/{r}/cells"]} == set(
        settings.robot_ids
    )
    assert recording.rows["robots/lcd"] >= len(settings.robot_ids)


def table(settings: GameSettings, robot_id: str, iteration: int) -> TableSnapshot:
    leader = robot_id == settings.robot_ids[0]
    rows = settings.cues if leader else settings.follower_rows
    columns = settings.leader_choices if leader else settings.n_actions
    grid = tuple(tuple(0.0 for _ in range(columns)) for _ in range(rows))
    return TableSnapshot(
        run=RUN,
        iteration=iteration,
        robot=robot_id,
        role="leader" if leader else "follower",
        successes=grid,
        tries=grid,
    )


def test_every_label_colour_reads_on_the_viewers_label_box():
    background = arena_view.LABEL_BACKGROUND
    inks = [
        arena_view.LABEL_INK,
        arena_view.WALL_COLOUR,
        arena_view.BOOKCASE_COLOUR,
        CONVERGED_COLOUR,
        TASK_CHANGE_COLOUR,
        *arena_view.PALETTE,
    ]
    for ink in inks:
        assert arena_view.contrast(ink, background) >= arena_view.MIN_LABEL_CONTRAST, ink
    # The pale colours the issue found unreadable fail the same rule.
    assert arena_view.contrast((250, 230, 120), background) < arena_view.MIN_LABEL_CONTRAST


def test_a_robots_status_line_fits_its_lcd():
    settings = GameSettings(robots=2, words=2, seed=1)
    leader = lcd_line(settings, "leader", 0, LeaderDecision(action=0, word=1, choice=2), 1)
    assert leader == "L c0 spin/high +"
    follower = lcd_line(settings, "f1", settings.follower_row(0), 1, 0)
    assert follower == "f1 hrd low>strai"
    silent = lcd_line(settings, "f1", settings.follower_row(None), 0, 0)
    assert silent.startswith("f1 hrd -->") and len(silent) <= 16


def test_robots_say_their_status_lines_while_a_dashboard_listens():
    settings = GameSettings(robots=3, words=2, seed=4, iterations=30)
    network = FakeNetwork()
    from bus.fake import FakeBus

    lines: list[RobotLcd] = []
    FakeBus(network).subscribe(keys.lcd(RUN, keys.ANY), RobotLcd, lines.append)
    world, _ = build(settings, network)
    assert world.wait_for_troupe(timeout_secs=1.0)
    outcome = world.play()
    assert outcome.completed
    by_iteration = {r.iteration: r for r in outcome.records}
    assert {line.robot for line in lines} == set(settings.robot_ids)
    for line in lines:
        record = by_iteration[line.iteration]
        if line.robot == "leader":
            sign = "+" if record.reinforcement else "-"
            assert line.text.startswith(f"L c{record.cue} ") and line.text.endswith(sign)
        else:
            assert line.text.startswith(f"{line.robot} hrd ")


def test_a_table_reads_as_aligned_text_with_each_rows_best_choice_starred():
    text = table_markdown(
        ((0.0, 7.0), (1.0, 0.0)), ((1.0, 7.0), (1.0, 0.0)), ["cue 0", "cue 1"], ["a", "b"]
    )
    lines = text.splitlines()
    assert lines[0] == "```" and lines[-1] == "```"
    assert lines[2].split() == ["cue", "0", "0.00", "(1)", "1.00", "(7)*"]
    assert lines[3].split() == ["cue", "1", "1.00", "(1)*", "-"]
    wide = table_markdown(((0.0,) * 9,), ((1.0,) * 9,), ["cue 0"], [f"c{i}" for i in range(9)])
    assert "c0 0.00 (1)*" in wide and "c5" not in wide


def test_the_timeline_has_a_row_per_cue_and_per_follower_word_and_marks_what_changed():
    settings = GameSettings(
        robots=2,
        words=2,
        seed=1,
        iterations=100,
        task_change_at=50,
        new_task=Task(appropriate=((1, 1), (0, 0))),
    )
    timeline = LexiconTimeline(settings)
    for iteration in range(1, 81):
        word = 0 if iteration < 40 else 1
        timeline.observe(view(iteration, settings, cue=0, word=word))
    names = [row.name for row in timeline.rows]
    assert names == ["cue 0", "cue 1", "f1 hears low", "f1 hears high"]
    spans = timeline.cue_rows[0].spans(timeline.last)
    assert [timeline.cue_rows[0].choices[e] for _, _, e in spans] == ["spin/low", "spin/high"]
    assert timeline.cue_rows[1].spans(timeline.last) == []
    recording = CountingRecording()
    timeline.log(recording, converged=12)  # type: ignore[arg-type]
    (parts,) = recording.logged["lexicon"]
    strips = parts[0]
    labels = [str(label) for label in strips.labels.pa_array.to_pylist()]
    assert "converged at 12" in labels and "task changed at 50" in labels


def test_a_status_line_longer_than_the_lcd_is_refused():
    from pydantic import ValidationError

    with pytest.raises(ValidationError):
        RobotLcd(run=RUN, iteration=1, robot="f1", text="x" * 17)


def test_a_population_dashboard_counts_and_drops_an_unreadable_round_line():
    from deploy.watch.population_live import PopulationWatcher
    from deploy.watch.population_view import PopulationView
    from schemas.population import PopulationSettings
    from schemas.population_messages import ArenaLog

    settings = PopulationSettings(robots=4, arenas=2, rounds=3, seed=1)
    watcher = PopulationWatcher(RUN, settings, PopulationView(settings, CountingRecording()))
    watcher.on_round_line(ArenaLog(run=RUN, arena=0, lines=("not json", '{"round": 1}')))
    assert watcher.counters["unreadable_round_line"] == 2
    assert watcher.next_round == 1 and not watcher.lines


def test_a_word_out_of_the_vocabulary_reads_in_the_radio_line_and_the_timeline():
    settings = GameSettings(robots=2, words=2, seed=1)
    dashboard = Dashboard(run=RUN, settings=settings, recording=CountingRecording())
    heard_wrong = IterationView(
        iteration=1,
        cue=0,
        actions={"leader": 0, "f1": 1},
        word=0,
        heard={"f1": 9},  # a robot of another program says it heard a word out of range
        reinforcement=0,
        poses={r: RobotPose(1.0, 1.0, 0.0) for r in settings.robot_ids},
    )
    dashboard.observe(heard_wrong)
    line = radio_line(heard_wrong, dashboard.timeline)
    assert "f1 heard w9" in line and line.endswith("; -")


def test_a_timeline_row_keeps_only_its_changes_and_draws_as_if_it_kept_every_iteration():
    choices = ["spin/low"] * 300 + ["straight/high"] * 5 + ["spin/low"] * 9_000
    kept, every = TimelineRow("cue 0"), TimelineRow("cue 0")
    for iteration, choice in enumerate(choices, start=2):
        kept.add(iteration, choice, 0 if choice.startswith("spin") else 1)
        every.iterations.append(iteration)
        every.choices.append(choice)
        every.actions.append(0 if choice.startswith("spin") else 1)
    assert kept.iterations == [2, 302, 307]
    for last in (100, 303, 305, 2_000, len(choices) + 1):
        drawn = [(a, b, kept.choices[e]) for a, b, e in kept.spans(last)]
        assert drawn == [(a, b, every.choices[e]) for a, b, e in every.spans(last)]
