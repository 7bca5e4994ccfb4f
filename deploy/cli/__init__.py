"""The command line: `talkbots` and its commands, each turning flags into a model and calling
the code that does the work."""

from deploy.cli.main import main

__all__ = ["main"]
