"""Log lines that say who and when: every line of a node starts `[run R <who> it N]`."""

from __future__ import annotations

import logging
from collections.abc import MutableMapping
from typing import Any


class IterationLog(logging.LoggerAdapter[logging.Logger]):
    """Prefixes every line with the run, the process (robot f1, world) and the iteration it
    is at; `iteration` is the node's to keep current."""

    def __init__(self, logger: logging.Logger, *, run: str, who: str) -> None:
        super().__init__(logger, {})
        self.where = f"run {run} {who}"
        self.iteration = 0

    def process(
        self, msg: Any, kwargs: MutableMapping[str, Any]
    ) -> tuple[Any, MutableMapping[str, Any]]:
        return f"[{self.where} it {self.iteration}] {msg}", kwargs
