"""`talkbots report`: the paper's experiments rerun from nothing, written as report.md with its
plots, side by side with the paper's figures."""

from deploy.experiments.report.document import build_report
from deploy.experiments.report.paper import experiments

__all__ = ["build_report", "experiments"]
