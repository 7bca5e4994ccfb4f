"""`talkbots soak`: a long run with faults on a schedule, then the offline audit of its logs.

The troupe runs unpaced with the supervisor restarting robots; every `kill_every` seconds one
robot (in turn) is killed with SIGKILL; radio loss bursts come from the game's radio flags.
After `seconds` the world is told to stop (SIGTERM: it ends the iteration, tells the robots,
writes its summary), and deploy.analysis.check audits the run.
"""

from __future__ import annotations

import logging
import os
import signal
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated

from pydantic import BaseModel, Field

from deploy import launch
from deploy.analysis.check import Audit, audit_run
from deploy.rigs.partition import PortPartition, check_partitions
from schemas.base import CLOSED
from schemas.flags import Flag
from schemas.processes import RUNS_DIR, RunsDir, TroupeOptions
from schemas.runfiles import RunFolder
from schemas.settings import GameSettings

log = logging.getLogger("talkbots.soak")


@dataclass
class SoakResult:
    run_dir: Path
    audit: Audit
    #: (seconds into the soak, robot, pid, epoch seconds) per kill.
    kills: list[tuple[float, str, int, float]] = field(default_factory=list)
    #: Per kill, seconds until the robot's next process was running.
    restarts: list[float] = field(default_factory=list)
    #: Per kill, seconds until the robot acted in an iteration again (None: it never did).
    recoveries: list[float | None] = field(default_factory=list)
    #: Per partition: (seconds into the soak, how long it lasted, seconds from the heal to
    #: the next iteration the whole troupe played, None if none).
    partitions: list[tuple[float, float, float | None]] = field(default_factory=list)
    #: Per partition: (seconds into the soak, how long it lasted, epoch seconds of the heal).
    heals: list[tuple[float, float, float]] = field(default_factory=list)


class SoakOptions(BaseModel):
    """`talkbots soak`: how long, and the faults on its schedule."""

    model_config = CLOSED

    seconds: Annotated[float, Field(ge=1), Flag(help="How long the troupe plays.")] = 60.0
    kill_every: Annotated[
        float,
        Field(ge=0.5),
        Flag(help="Kill one robot (in turn) with SIGKILL this often; the supervisor restarts."),
    ] = 10.0
    runs_dir: RunsDir = RUNS_DIR
    run_id: str | None = None
    kill_world: Annotated[bool, Flag(help="Kill the world too, in turn with the robots.")] = False
    partition_every: Annotated[
        float,
        Field(ge=0),
        Flag(help="Cut the world off from the robots this often (root: an nftables rule)."),
    ] = 0.0
    partition_secs: Annotated[
        float,
        Field(ge=1, le=25),
        Flag(help="How long each partition lasts (over the 10 s lease: both sides see it)."),
    ] = 12.0


def soak(settings: GameSettings, options: SoakOptions) -> SoakResult:
    if options.partition_every:
        check_partitions()  # before any process is started
    with launch.Supervisor(options.runs_dir, who="soak") as supervisor:
        troupe_options = TroupeOptions(runs_dir=options.runs_dir, run_id=options.run_id)
        troupe = launch.start_troupe(settings, troupe_options, supervisor)
        result = _soak_troupe(troupe, options)
    launch.finish_summary(troupe)
    result.audit = audit_run(troupe.run_dir)
    result.recoveries = recoveries(troupe.run_dir, result.kills, result.restarts)
    records = RunFolder(troupe.run_dir).read_log()
    for at, lasted, healed_at in result.heals:
        back = next((r.at for r in records if r.at and r.at > healed_at and not r.missing), None)
        result.partitions.append((at, lasted, None if back is None else back - healed_at))
    return result


def _soak_troupe(troupe: launch.TroupeRun, options: SoakOptions) -> SoakResult:
    """Kill and partition on schedule while the supervisor keeps the troupe going."""
    result = SoakResult(troupe.run_dir, Audit())
    done = threading.Event()
    port = RunFolder(troupe.run_dir).endpoint_port()
    partition = PortPartition(port) if options.partition_every else None
    scheduler = threading.Thread(
        target=_kill_on_schedule,
        args=(troupe, options, result, done),
        name="soak-faults",
        daemon=True,
    )
    cutter = threading.Thread(
        target=_cut_on_schedule,
        args=(partition, options, result, done),
        name="soak-partitions",
        daemon=True,
    )
    scheduler.start()
    if partition is not None:
        cutter.start()
    try:
        limit = int(options.seconds / max(options.kill_every, 0.1)) + 2
        launch.supervise(troupe, restart_policy="on-failure", max_restarts=limit)
    finally:
        done.set()
        scheduler.join(timeout=10)
        if partition is not None:
            cutter.join(timeout=options.partition_secs + 10)
            partition.heal()
    return result


def _cut_on_schedule(
    partition: PortPartition | None, options: SoakOptions, result: SoakResult, done: threading.Event
) -> None:
    """Cut the world off every partition_every seconds for partition_secs, until done."""
    if partition is None:
        return
    begun = time.monotonic()
    while not done.wait(options.partition_every):
        if time.monotonic() + options.partition_secs > begun + options.seconds:
            break
        cut_at = time.monotonic()
        partition.cut()
        log.warning("soak: partitioned the world's port for %.0f s", options.partition_secs)
        done.wait(options.partition_secs)
        partition.heal()
        result.heals.append((cut_at - begun, time.monotonic() - cut_at, time.time()))
        log.warning("soak: healed the partition")


def _kill_on_schedule(
    troupe: launch.TroupeRun, options: SoakOptions, result: SoakResult, done: threading.Event
) -> None:
    """From the first iteration on, SIGKILL a robot (in turn; the world too with kill_world)
    every kill_every seconds; after `seconds`, tell the world to stop."""
    log_path = RunFolder(troupe.run_dir).log
    while not done.is_set() and not (log_path.exists() and log_path.stat().st_size):
        done.wait(0.1)
    started = time.monotonic()
    victims = [c for c in troupe.children if c.robot_id is not None]
    if options.kill_world:  # the world too, in turn: it is restarted and takes up its log
        victims += [c for c in troupe.children if c.role == "world"]
    end, turn = started + options.seconds, 0
    next_kill = started + options.kill_every
    while not done.wait(max(0.0, min(next_kill, end) - time.monotonic())):
        now = time.monotonic()
        if now >= end:
            break
        victim = victims[turn % len(victims)]
        turn, next_kill = turn + 1, now + options.kill_every
        if victim.process.poll() is not None:
            continue
        old_pid = victim.pid
        os.kill(old_pid, signal.SIGKILL)
        result.kills.append((now - started, victim.name, old_pid, time.time()))
        log.warning("soak: killed %s (pid %d)", victim.name, old_pid)
        while victim.pid == old_pid and not done.wait(0.05):
            pass
        result.restarts.append(time.monotonic() - now)
    world = troupe.child("world")
    if world is not None and world.running():
        world.process.send_signal(signal.SIGTERM)


def recoveries(
    run_dir: Path, kills: list[tuple[float, str, int, float]], restarts: list[float]
) -> list[float | None]:
    """Per kill: seconds from the kill to the end of the first iteration, ending after the
    robot's new process started, in which the robot acted (None: it never did)."""
    records = RunFolder(run_dir).read_log()
    found: list[float | None] = []
    for (_, robot_id, _, killed_at), restarted in zip(kills, restarts, strict=False):
        back = next(
            (
                r.at
                for r in records
                if r.at and r.at > killed_at + restarted and robot_id not in r.missing
            ),
            None,
        )
        found.append(None if back is None else back - killed_at)
    return found
