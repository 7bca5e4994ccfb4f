"""How commands print: a console wide enough for the trace table, JSON documents on disk."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    # Robot processes never come here; rich is imported only where it is used.
    from rich.console import Console


def wide_console() -> Console:
    """A console at least as wide as the trace table, so a piped run does not fold its rows."""
    from rich.console import Console

    return Console(width=max(Console().width, 120))


def write_json(path: Path, document: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(document, indent=1) + "\n", encoding="utf-8")
