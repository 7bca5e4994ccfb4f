"""What a robot process runs first, whether it starts on its own (`python -m agents`) or is
forked by the robot starter (agents/starter.py), which has run it once for all its robots.

A robot hashes nothing, yet pydantic imports `secrets`, which loads OpenSSL's libcrypto
through `_hashlib`: 3.6 MiB of every robot's resident memory, against a budget of 60 MB. With
`_hashlib` marked missing, hashlib and hmac fall back to their built-in implementations; TLS
is zenoh's own (rustls) and is untouched. Pydantic's plugins are off: looking them up reads the
entry points of every installed package, and a troupe of 64 robots started about 1.8 s sooner
without it (13.1 -> 11.3 s). OpenBLAS keeps to the calling thread: a robot's tables are far
too small for its threads, and a starter must hold no thread but its own when it forks.
"""

from __future__ import annotations

import os
import sys
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from schemas.command_line import LazyGroup

#: The robot commands, each imported only when it runs (schemas.command_line.LazyGroup).
ROBOT_COMMANDS = {
    "robot": "agents.process:robot",
    "population-robot": "agents.population_process:population_robot",
}


def prepare_interpreter() -> None:
    """Before anything imports pydantic or numpy."""
    sys.modules["_hashlib"] = None  # type: ignore[assignment]
    os.environ.setdefault("PYDANTIC_DISABLE_PLUGINS", "__all__")
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def robot_group() -> LazyGroup:
    """`python -m agents`: the robot commands, without the rest of the command line."""
    # Imported here: this module is imported before prepare_interpreter runs.
    from schemas.command_line import command_group

    return command_group("A talkbots robot process.", lazy=ROBOT_COMMANDS)
