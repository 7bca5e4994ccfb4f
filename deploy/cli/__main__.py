"""`python -m deploy.cli ...`: the talkbots command line."""

from deploy.cli import main

main(prog_name="talkbots")
