"""`python -m agents robot ...`: a robot process, started lean (agents/entry.py). Launchers
fork robots from a robot starter instead (agents/starter.py); remote hosts and people start
them so."""

from agents.entry import prepare_interpreter, robot_group

prepare_interpreter()
robot_group()(prog_name="talkbots")
