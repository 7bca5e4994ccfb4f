"""`talkbots dashboard --run-dir`: the dashboard's view of a finished run, from its folder
alone (a run made with `--dashboard none`): the world's log gives every iteration (poses
included) and what each robot's status line said, the summary the final tables and radio
counters. The same Dashboard draws it, with every iteration kept."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import rerun as rr

from agents.brains import LeaderDecision, make_leader
from agents.randomness import DecisionSource
from agents.telemetry import lcd_line
from deploy.watch.dashboard import Dashboard
from deploy.watch.iteration_view import IterationView, RobotPose
from schemas.messages import RadioStats, RobotLcd, TableSnapshot
from schemas.runfiles import LogEntry, RunFolder, RunSummary
from schemas.settings import GameSettings

#: A replayed run is drawn as frames this many iterations apart (the series and the lexicon's
#: timeline get a point each).
FRAME_ITERATIONS = 50


def view_of(settings: GameSettings, entry: LogEntry) -> IterationView:
    """A log line as the world's state message tells it (a robot that did not act: None)."""
    leader, *followers = settings.robot_ids
    acted = zip(followers, entry.follower_actions, strict=True)
    actions = {leader: entry.leader_action, **dict(acted)}
    heard = dict(zip(followers, entry.heard or (entry.word,) * len(followers), strict=True))
    return IterationView(
        iteration=entry.iteration,
        cue=entry.cue,
        actions={r: (None if a < 0 else a) for r, a in actions.items()},
        word=None if entry.word < 0 else entry.word,
        heard=heard,
        reinforcement=entry.reinforcement,
        poses={r: RobotPose(x, y, h) for r, (x, y, h) in entry.poses.items()},
    )


def lcd_of(settings: GameSettings, run: str, view: IterationView) -> Iterator[RobotLcd]:
    """What each robot's status line said of the iteration (it learned from it)."""
    leader = settings.robot_ids[0]
    word = view.word
    for robot_id, action in view.actions.items():
        if action is None:
            continue
        if robot_id == leader:
            if word is None:
                continue
            decided: int | LeaderDecision = LeaderDecision(action=action, word=word, choice=0)
            row = view.cue
        else:
            decided, row = action, settings.follower_row(view.heard.get(robot_id))
        text = lcd_line(settings, robot_id, row, decided, view.reinforcement)
        yield RobotLcd(run=run, iteration=view.iteration, robot=robot_id, text=text)


def final_tables(settings: GameSettings, run: str, summary: RunSummary) -> Iterator[TableSnapshot]:
    last = max(summary.iterations_run or 1, 1)
    verbs = settings.composition[0] if settings.composition is not None else 0
    # The summary keeps no word map: a bound or compositional leader's is drawn from the seed
    # when the run starts, so the same draw gives it again.
    word_map = make_leader(settings, DecisionSource(settings.seed)).word_map
    for index, robot_id in enumerate(settings.robot_ids):
        table = summary.tables.get(robot_id)
        if table is None:
            continue
        rows = len(table["tries"])
        split = verbs if index == 0 else verbs + 1
        yield TableSnapshot(
            run=run,
            iteration=last,
            robot=robot_id,
            role="leader" if index == 0 else "follower",
            successes=tuple(tuple(map(float, row)) for row in table["successes"]),
            tries=tuple(tuple(map(float, row)) for row in table["tries"]),
            word_map=word_map if index == 0 else None,
            parts=(split, rows - split) if settings.compositional else (),
            final=True,
        )


def replay(run_dir: Path, recording: rr.RecordingStream) -> Dashboard:
    """Draw a finished run into `recording`; ValueError naming the file if one is unreadable."""
    folder = RunFolder(run_dir)
    summary = RunSummary.model_validate_json(folder.summary.read_text(encoding="utf-8"))
    settings = summary.settings
    run = summary.run or run_dir.name
    dashboard = Dashboard(run=run, settings=settings, recording=recording, full_detail=True)
    for entry in folder.read_log():
        view = view_of(settings, entry)
        dashboard.observe(view)
        for line in lcd_of(settings, run, view):
            dashboard.on_lcd(line)
        if entry.iteration % FRAME_ITERATIONS == 0:
            dashboard.flush()
    for snapshot in final_tables(settings, run, summary):
        dashboard.on_table(snapshot)
    last = max(summary.iterations_run or 1, 1)
    for link in summary.radio_links:
        counters = {k: v for k, v in link.items() if k in RadioStats.model_fields}
        where = {"run": run, "iteration": last, "robot": link["receiver"], "final": True}
        dashboard.on_radio_stats(RadioStats.model_validate({**counters, **where}))
    dashboard.flush()
    return dashboard
