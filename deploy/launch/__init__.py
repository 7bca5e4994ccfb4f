"""Launching and supervising a troupe's processes: on this machine (`run`), one host's share
of a plan (`launch --host`), every host's share (`launch --ssh`), under one supervisor."""

from bus.transport import free_port
from deploy.launch.children import Child, child_command, wait_for_listener
from deploy.launch.local import TroupeRun, dashboard_url, start_troupe, supervise
from deploy.launch.progress import LineCounter
from deploy.launch.results import (
    exit_code,
    finish_summary,
    play_to_end,
    read_records,
    write_run_json,
)
from deploy.launch.supervisor import Supervisor

__all__ = [
    "Child",
    "LineCounter",
    "Supervisor",
    "TroupeRun",
    "child_command",
    "dashboard_url",
    "exit_code",
    "finish_summary",
    "free_port",
    "play_to_end",
    "read_records",
    "start_troupe",
    "supervise",
    "wait_for_listener",
    "write_run_json",
]
