"""Reading the TOML files a person writes (tasks, radio configs, launch plans): a file that
cannot be read or parsed is a ValueError of one line naming what it was meant to be."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from pydantic import ValidationError


def read_toml(path: Path, what: str) -> dict[str, Any]:
    """The document of `path`; `what` names it in errors ("task file", "plan")."""
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as error:
        raise ValueError(f"{what} {path}: cannot read it ({error.strerror})") from error
    except tomllib.TOMLDecodeError as error:
        raise ValueError(f"{what} {path}: not valid TOML ({error})") from error


def refusal(error: ValidationError, what: str, path: Path) -> ValueError:
    """A document's first validation error in one line, naming the file and the field."""
    first = error.errors()[0]
    where = ".".join(str(p) for p in first["loc"])
    message = str(first["msg"]).removeprefix("Value error, ")
    return ValueError(f"{what} {path}: {where + ': ' if where else ''}{message}")
