"""The robot process: its options, its main (open the bus, build the node, loop) and its
command, which `python -m agents robot` and `talkbots robot` both run."""

from __future__ import annotations

import os
import threading
import time
from typing import Any

import click

from agents.checkpoint import remove_orphans
from agents.node import RobotNode
from agents.roles import FollowerNode, robot_node
from bus.lifecycle import EXIT_FAILED, EXIT_INTERRUPTED, EXIT_OK, exit_now_if_stuck, on_signals
from bus.session import ZenohBus
from schemas.command_line import model_options
from schemas.processes import RobotOptions, process_options

#: A robot told to stop waits this long for the last reinforcement before it stops anyway.
STOP_GRACE_SECS = 2.0
#: A follower acts on silence when its iteration's transmission has not come in this long:
#: long enough for TCP to retransmit through 20% loss (seen up to 2.5 s), short enough that its
#: action still reaches the world within the world's default 10 s action timeout.
RADIO_TIMEOUT_SECS = 5.0
#: A robot whose world has left waits this long for it (a restart, a healed partition).
WORLD_GRACE_SECS = 30.0
#: A stopped robot waits this long for the world to acknowledge its final messages, saying
#: them again every FINALS_RESEND_SECS: leaving at once could take them with it (seen under
#: 20% loss, where a robot's final status missed the world's 15 s wait).
FINALS_ACK_SECS = 10.0
FINALS_RESEND_SECS = 1.0


def robot_main(options: RobotOptions) -> int:
    stop = threading.Event()
    if options.checkpoint_dir is not None:
        options.checkpoint_dir.mkdir(parents=True, exist_ok=True)
        remove_orphans(options.checkpoint_dir)
    on_signals(stop.set)
    with ZenohBus(options.transport) as bus:
        node = robot_node(bus, options)
        node.connect()
        node.log.info("present (pid %d), waiting for the world", os.getpid())
        deadline = time.monotonic() + options.start_timeout_secs
        code = EXIT_OK
        while not node.stopped.is_set():
            if stop.is_set():
                node.log.info("interrupted")
                code = EXIT_INTERRUPTED
                break
            if node.superseded.is_set():
                code = EXIT_FAILED
                break
            if node.brain is None and time.monotonic() > deadline:
                node.log.error("no start from the world within %.0f s", options.start_timeout_secs)
                code = EXIT_FAILED
                break
            if isinstance(node, FollowerNode):
                node.expire_silent_transmissions(timeout_secs=RADIO_TIMEOUT_SECS)
            if node.stop_overdue(grace_secs=STOP_GRACE_SECS):
                node.force_stop()
            if node.world_gone(grace_secs=WORLD_GRACE_SECS):
                node.force_stop(f"the world has been gone {WORLD_GRACE_SECS:.0f} s")
                # Exit 0 says this robot played its run (launchers rely on it): one never
                # started did not.
                code = EXIT_OK if node.brain is not None else EXIT_FAILED
            node.stopped.wait(0.2)
        if code == EXIT_OK:
            wait_for_acknowledgement(node, stop)
    return exit_now_if_stuck(bus, code)


def wait_for_acknowledgement(node: RobotNode, interrupted: threading.Event) -> None:
    deadline = time.monotonic() + FINALS_ACK_SECS
    while not node.acknowledged.wait(FINALS_RESEND_SECS):
        if interrupted.is_set() or not node.world_present() or time.monotonic() > deadline:
            if node.world_present() and not interrupted.is_set():
                node.log.warning("the world never acknowledged my final messages")
            return
        node.resend_finals()


@click.command()
@model_options(RobotOptions)
@click.pass_context
def robot(context: click.Context, /, **flags: Any) -> None:
    """One robot process: learner, sensor and radio modules on the bus."""
    context.exit(robot_main(process_options(RobotOptions, flags, identity=lambda o: o.robot_id)))
