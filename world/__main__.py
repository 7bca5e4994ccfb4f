"""`python -m world world ...`: the world process, without the rest of the command line (and,
as a robot, without pydantic's plugins: see agents/__main__.py)."""

import os

os.environ.setdefault("PYDANTIC_DISABLE_PLUGINS", "__all__")

from schemas.command_line import command_group

worlds = {"world": "world.process:world", "arena": "world.arena_process:arena"}
command_group("The talkbots world process.", lazy=worlds)(prog_name="talkbots")
