"""What a launcher reads of a run while it plays: how far its log has come."""

from __future__ import annotations

import os
from pathlib import Path


class LineCounter:
    """Lines in a growing file, reading only what was added since the last count (counting
    the whole log every poll made the launcher's cost grow with the run)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.offset = 0
        self.lines = 0

    def count(self) -> int:
        try:
            with self.path.open("rb") as file:
                if file.seek(0, os.SEEK_END) < self.offset:
                    self.offset = self.lines = 0  # cut shorter (a resumed world's torn line)
                file.seek(self.offset)
                added = file.read()
        except FileNotFoundError:
            return self.lines
        complete = added.rfind(b"\n") + 1
        self.lines += added.count(b"\n", 0, complete)
        self.offset += complete
        return self.lines
