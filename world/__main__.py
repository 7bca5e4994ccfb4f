"""`python -m world world ...`: the world process, without the rest of the command line (and,
as a robot, without pydantic's plugins: see agents/__main__.py)."""

import os

os.environ.setdefault("PYDANTIC_DISABLE_PLUGINS", "__all__")

from schemas.command_line import command_group
from world.arena_process import arena
from world.process import world

entry = command_group("The talkbots world process.")
entry.add_command(world)
entry.add_command(arena)
entry(prog_name="talkbots")
