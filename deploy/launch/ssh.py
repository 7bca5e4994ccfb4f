"""`talkbots launch PLAN --ssh`: every host's share of a plan, each started where it runs.

A host with `ssh = "user@host"` is started over ssh (`ssh user@host COMMAND launch PLAN --host
NAME`), any other host here, each as `talkbots launch PLAN --host NAME`; then this waits for all
of them and says how each ended. The plan and any --secure folder must be at the same paths on
every host.
"""

from __future__ import annotations

import shlex
import signal
import sys
from collections.abc import Sequence
from pathlib import Path

from deploy.launch.children import end_children, signal_children, start_child
from deploy.launch.supervisor import Supervisor
from schemas.plan import Host, LaunchPlan
from schemas.population_plan import PopulationPlan
from schemas.processes import LaunchOptions, launch_argv

POLL_SECS = 0.2


def share_command(plan_path: Path, host: Host, options: LaunchOptions) -> list[str]:
    """The argv that starts one host's share: over ssh, or here."""
    share = LaunchOptions(
        host_name=host.name, runs_dir=options.runs_dir.resolve(), secure=options.secure
    )
    arguments = launch_argv(plan_path.resolve(), share)
    if host.ssh is None:
        return [sys.executable, "-m", "deploy.cli", *arguments]
    remote = " ".join([host.command, *(shlex.quote(a) for a in arguments)])
    ssh_options = [f for option in options.ssh_options for f in ("-o", option)]
    # BatchMode: a host that would ask for a password fails at once instead of hanging.
    return ["ssh", "-o", "BatchMode=yes", *ssh_options, host.ssh, remote]


def launch_everywhere(
    plan: LaunchPlan | PopulationPlan, plan_path: Path, options: LaunchOptions
) -> int:
    """Start every host's share and wait for all; 0 if every share ended well. An ending
    signal is passed on to every share as SIGINT (each then stops its own processes)."""
    logs = options.runs_dir / plan.run
    logs.mkdir(parents=True, exist_ok=True)
    hosts: Sequence[Host] = plan.hosts
    with Supervisor(logs, who="launch-ssh") as supervisor:
        for host in hosts:
            argv = share_command(plan_path, host, options)
            share = start_child(logs, f"launch-{host.name}", "share", None, argv)
            supervisor.children.append(share)
            where = host.ssh or "this machine"
            print(f"{host.name}: started on {where} (pid {share.pid})", file=sys.stderr)
        shares = supervisor.children
        while not supervisor.interrupted.is_set() and any(s.running() for s in shares):
            supervisor.wait_on(shares, POLL_SECS)
        if supervisor.interrupted.is_set():
            signal_children(shares, signal.SIGINT)
            end_children(shares)
    for host, share in zip(hosts, shares, strict=True):
        code = share.process.returncode
        outcome = "ended well" if code == 0 else f"failed (exit code {code})"
        print(f"{host.name}: {outcome}; log {share.log_path}", file=sys.stderr)
    return supervisor.exit_code()
