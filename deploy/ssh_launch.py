"""`talkbots launch PLAN --ssh`: every host's share of a plan, each started where it runs.

A host with `ssh = "user@host"` is started over ssh (`ssh user@host COMMAND launch PLAN --host
NAME`), any other host here, each as `talkbots launch PLAN --host NAME`; then this waits for all
of them and says how each ended. The plan and any --secure folder must be at the same paths on
every host.
"""

from __future__ import annotations

import contextlib
import shlex
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import IO

from deploy.launch import ctrl_c_caught
from schemas.plan import HostPlan, LaunchPlan

POLL_SECS = 0.2


@dataclass
class Share:
    host: str
    process: subprocess.Popen[bytes]
    log_path: Path
    log_file: IO[bytes]


def share_arguments(
    plan_path: Path, host: HostPlan, *, runs_dir: Path, secure: Path | None
) -> list[str]:
    arguments = ["launch", str(plan_path), "--host", host.name, "--runs-dir", str(runs_dir)]
    return arguments + ([] if secure is None else ["--secure", str(secure)])


def share_command(
    plan_path: Path,
    host: HostPlan,
    *,
    runs_dir: Path,
    secure: Path | None,
    ssh_options: tuple[str, ...],
) -> list[str]:
    """The argv that starts one host's share: over ssh, or here."""
    arguments = share_arguments(plan_path, host, runs_dir=runs_dir, secure=secure)
    if host.ssh is None:
        return [sys.executable, "-m", "deploy.cli", *arguments]
    remote = " ".join([host.command, *(shlex.quote(a) for a in arguments)])
    options = [f for option in ssh_options for f in ("-o", option)]
    # BatchMode: a host that would ask for a password fails at once instead of hanging.
    return ["ssh", "-o", "BatchMode=yes", *options, host.ssh, remote]


def launch_everywhere(
    plan: LaunchPlan,
    plan_path: Path,
    *,
    runs_dir: Path,
    secure: Path | None,
    ssh_options: tuple[str, ...] = (),
) -> int:
    """Start every host's share and wait for all; 0 if every share ended well."""
    logs = runs_dir / plan.run
    logs.mkdir(parents=True, exist_ok=True)
    shares: list[Share] = []
    for host in plan.hosts:
        argv = share_command(
            plan_path.resolve(),
            host,
            runs_dir=runs_dir.resolve(),
            secure=secure,
            ssh_options=ssh_options,
        )
        log_path = logs / f"launch-{host.name}.log"
        log_file = log_path.open("wb")
        process = subprocess.Popen(
            argv, stdout=log_file, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL
        )
        shares.append(Share(host.name, process, log_path, log_file))
        where = host.ssh or "this machine"
        print(f"{host.name}: started on {where} (pid {process.pid})", file=sys.stderr)
    try:
        with ctrl_c_caught() as interrupted:
            while not interrupted.is_set() and any(s.process.poll() is None for s in shares):
                with contextlib.suppress(subprocess.TimeoutExpired):
                    next(s for s in shares if s.process.poll() is None).process.wait(POLL_SECS)
            if interrupted.is_set():
                for share in shares:
                    if share.process.poll() is None:
                        share.process.send_signal(signal.SIGINT)
                deadline = time.monotonic() + 10
                for share in shares:
                    with contextlib.suppress(subprocess.TimeoutExpired):
                        share.process.wait(timeout=max(0.1, deadline - time.monotonic()))
                    if share.process.poll() is None:
                        share.process.kill()
                        share.process.wait()
    finally:
        for share in shares:
            share.log_file.close()
    for share in shares:
        code = share.process.returncode
        outcome = "ended well" if code == 0 else f"failed (exit code {code})"
        print(f"{share.host}: {outcome}; log {share.log_path}", file=sys.stderr)
    if interrupted.is_set():
        return 130
    return 0 if all(s.process.returncode == 0 for s in shares) else 1
