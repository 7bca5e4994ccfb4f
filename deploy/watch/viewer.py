"""`talkbots dashboard`'s main: open the recording's sink (a file, the native viewer, a web
viewer, a running viewer) with the layout, then watch the run until it stops."""

from __future__ import annotations

import importlib
import os
import threading
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import quote

import rerun as rr
import rerun.blueprint as rrb

from bus import keys
from deploy.watch.dashboard import FINAL_TABLES_WAIT_SECS, FRAME_SECS, Dashboard
from schemas.settings import GameSettings
from schemas.transport import TransportSettings


def blueprint(ids: list[str]) -> rrb.Blueprint:
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial2DView(name="Arena", origin="/arena"),
                rrb.Spatial2DView(name="Lexicon", origin="/lexicon"),
                row_shares=[3, 2],
            ),
            rrb.Vertical(
                rrb.TextDocumentView(name="Status", origin="/status"),
                rrb.Tabs(
                    *(
                        rrb.TextDocumentView(name=f"table {r}", origin=f"/tables/{r}/cells")
                        for r in ids
                    )
                ),
                rrb.TimeSeriesView(name="Success", origin="/metrics"),
                rrb.Tabs(
                    rrb.TextLogView(name="Radio log", origin="/radio/log"),
                    rrb.TextLogView(name="LCD", origin="/robots"),
                    rrb.TimeSeriesView(name="Radio", origin="/radio/links"),
                ),
                row_shares=[3, 2, 2, 2],
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


@dataclass(frozen=True)
class Sink:
    """Where a recording goes: a file, the native viewer, a running viewer, or a web viewer
    served from here."""

    mode: str
    save_path: str | None = None
    url: str | None = None
    web_port: int | None = None
    grpc_port: int | None = None

    def open(self, recording: rr.RecordingStream, layout: rrb.Blueprint) -> None:
        if self.mode == "save":
            assert self.save_path is not None
            recording.save(self.save_path, default_blueprint=layout)
        elif self.mode == "spawn":
            recording.spawn(default_blueprint=layout)
        elif self.mode == "url":
            recording.connect_grpc(self.url, default_blueprint=layout)
        else:
            proxy = recording.serve_grpc(grpc_port=self.grpc_port, default_blueprint=layout)
            rr.serve_web_viewer(web_port=self.web_port, open_browser=False, connect_to=proxy)
            address = f"http://127.0.0.1:{self.web_port}/?url={quote(proxy, safe='')}"
            print(f"dashboard: {address}", flush=True)

    def keep_serving(self, what: str, stop: threading.Event) -> None:
        """A web viewer stays up after its run, until a signal ends it, and says so."""
        if self.mode != "web" or stop.is_set():
            return
        print(
            f"dashboard: {what}; still serving its view (pid {os.getpid()}): "
            "Ctrl-C or `kill` that pid ends it",
            flush=True,
        )
        while not stop.is_set():
            stop.wait(0.5)


def dashboard_main(
    *,
    run: str,
    settings: GameSettings,
    transport: TransportSettings,
    sink: Sink,
    stop: threading.Event,
) -> int:
    """Open the recording's sink, watch the run until it stops (or `stop` is set)."""
    import uuid

    from bus.session import ZenohBus

    # Topographic similarity's scipy.stats, imported before this dashboard says it is present
    # (the world waits for that): the import is 0.6 s of CPU, which the first slow frame
    # took from the troupe while it played.
    importlib.import_module("scipy.stats")
    ids = settings.robot_ids
    recording = rr.RecordingStream("talkbots", recording_id=run)
    sink.open(recording, blueprint(ids))
    dashboard = Dashboard(
        run=run, settings=settings, recording=recording, full_detail=sink.mode == "save"
    )
    instance = uuid.uuid4().hex[:12]
    with ZenohBus(transport) as bus:
        dashboard.connect(bus)
        bus.declare_presence(keys.alive(run, f"dashboard-{instance}") + f"/{instance}")
        while not stop.is_set() and not dashboard.finished.is_set():
            dashboard.finished.wait(FRAME_SECS)
            dashboard.poll()
        if dashboard.finished.is_set():
            deadline = FINAL_TABLES_WAIT_SECS
            waited = threading.Event()
            while len(dashboard.final_tables) < len(ids) and deadline > 0 and not stop.is_set():
                waited.wait(0.1)
                deadline -= 0.1
        dashboard.flush()
        sink.keep_serving(f"run {run} is over", stop)
    recording.flush()
    recording.disconnect()
    return 0


def replay_main(
    *, run_dir: Path, settings: GameSettings | None, sink: Sink, stop: threading.Event
) -> int:
    """Draw a finished run (a population's, if `settings` is None) from its folder."""
    from deploy.watch.population_view import population_blueprint, replay_population
    from deploy.watch.replay import replay

    recording = rr.RecordingStream("talkbots", recording_id=run_dir.name)
    if settings is None:
        sink.open(recording, population_blueprint())
        drawn = f"{replay_population(run_dir, recording)} rounds"
    else:
        sink.open(recording, blueprint(settings.robot_ids))
        drawn = f"{replay(run_dir, recording).last_iteration} iterations"
    recording.flush()
    if sink.mode == "save":
        print(f"dashboard: {drawn} into {sink.save_path}", flush=True)
    sink.keep_serving(f"run {run_dir.name} drawn", stop)
    recording.disconnect()
    return 0
