"""`talkbots dashboard`'s main: open the recording's sink (a file, the native viewer, a web
viewer, a running viewer) with the layout, then watch the run until it stops."""

from __future__ import annotations

import os
import threading
from typing import Any
from urllib.parse import quote

import rerun as rr
import rerun.blueprint as rrb

from bus import keys
from deploy.watch.dashboard import FINAL_TABLES_WAIT_SECS, FRAME_SECS, Dashboard
from schemas.settings import GameSettings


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


def dashboard_main(
    *,
    run: str,
    settings: GameSettings,
    transport: Any,
    mode: str,
    save_path: str | None,
    url: str | None,
    web_port: int | None,
    grpc_port: int | None,
    stop: threading.Event,
) -> int:
    """Open the recording's sink, watch the run until it stops (or `stop` is set)."""
    import uuid

    from bus.session import ZenohBus

    ids = settings.robot_ids
    recording = rr.RecordingStream("talkbots", recording_id=run)
    layout = blueprint(ids)
    if mode == "save":
        assert save_path is not None
        recording.save(save_path, default_blueprint=layout)
    elif mode == "spawn":
        recording.spawn(default_blueprint=layout)
    elif mode == "url":
        recording.connect_grpc(url, default_blueprint=layout)
    else:
        proxy = recording.serve_grpc(grpc_port=grpc_port, default_blueprint=layout)
        rr.serve_web_viewer(web_port=web_port, open_browser=False, connect_to=proxy)
        print(f"dashboard: http://127.0.0.1:{web_port}/?url={quote(proxy, safe='')}", flush=True)
    dashboard = Dashboard(
        run=run, settings=settings, recording=recording, full_detail=mode == "save"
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
        if mode == "web" and not stop.is_set():
            print(
                f"dashboard: run {run} is over; still serving its view (pid {os.getpid()}): "
                "Ctrl-C or `kill` that pid ends it",
                flush=True,
            )
        while mode == "web" and not stop.is_set():
            stop.wait(0.5)  # keep serving the finished run until told to stop
    dashboard.flush()
    recording.flush()
    recording.disconnect()
    return 0
