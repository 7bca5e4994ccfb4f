"""`python -m agents robot ...`: a robot process, started lean; the launcher starts robots so.

It imports nothing of the command line's other commands. A robot hashes nothing, yet pydantic
imports `secrets`, which loads OpenSSL's libcrypto through `_hashlib`: 3.6 MiB of every robot's
resident memory, against a budget of 60 MB. With `_hashlib` marked missing, hashlib and hmac
fall back to their built-in implementations; TLS is zenoh's own (rustls) and is untouched.
Pydantic's plugins are off: looking them up reads the entry points of every installed package,
and a troupe of 64 robots started about 1.8 s sooner without it (13.1 -> 11.3 s).
"""

import os
import sys

sys.modules["_hashlib"] = None  # type: ignore[assignment]
os.environ.setdefault("PYDANTIC_DISABLE_PLUGINS", "__all__")

from schemas.command_line import command_group  # noqa: E402

robots = {
    "robot": "agents.process:robot",
    "population-robot": "agents.population_process:population_robot",
}
command_group("A talkbots robot process.", lazy=robots)(prog_name="talkbots")
