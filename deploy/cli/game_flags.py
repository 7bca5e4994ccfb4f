"""The game flags of `run`, `sweep` and `soak`: GameSettings' own flags, and the settings
built from them."""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any, TypeVar

from schemas.command_line import from_flags, model_options
from schemas.flags import flag_fields
from schemas.settings import GameSettings

F = TypeVar("F", bound=Callable[..., Any])


def game_options(*, default_iterations: int, default_seed: int = 0) -> Callable[[F], F]:
    """The command takes GameSettings' flags and receives one `settings` argument; iterations
    and the seed default to the command's own."""
    defaults = {"iterations": default_iterations, "seed": default_seed}
    # The model words a bad number (the flag's name, then why), not click.
    add_flags = model_options(GameSettings, ranges=False, defaults=defaults)
    names = [spec.parameter for spec in flag_fields(GameSettings)]

    def decorate(command: F) -> F:
        @functools.wraps(command)
        def wrapper(**kwargs: Any) -> Any:
            flags = {name: kwargs.pop(name) for name in names}
            return command(settings=from_flags(GameSettings, flags), **kwargs)

        return add_flags(wrapper)  # type: ignore[return-value]

    return decorate
