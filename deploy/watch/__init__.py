"""Watching a run: the live rerun dashboard and the printed Table-1 trace."""
