"""`python -m world world ...`: the world process, without the rest of the command line."""

from schemas.command_line import command_group
from world.process import world

entry = command_group("The talkbots world process.")
entry.add_command(world)
entry(prog_name="talkbots")
