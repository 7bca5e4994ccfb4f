"""The command line's side of the flags: click options from a model's fields (a bool a switch,
a Literal a choice, a constrained number a range, a Path a path, a tuple a repeatable flag; the
model's default is the default, shown in --help and written nowhere else), and the model built
back from what click parsed. Click passes None for every flag not given, so the model alone
fills defaults.
"""

from __future__ import annotations

import importlib
import typing
from collections.abc import Callable, Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any, Literal, TypeVar

import annotated_types
import click
from pydantic import BaseModel, ValidationError

from schemas.flags import FlagField, describe, flag_fields

F = TypeVar("F", bound=Callable[..., Any])
Model = TypeVar("Model", bound=BaseModel)


def _bounds(constraints: tuple[Any, ...]) -> dict[str, Any]:
    bounds: dict[str, Any] = {}
    for constraint in constraints:
        for kind, key, is_open in (
            (annotated_types.Ge, "min", False),
            (annotated_types.Gt, "min", True),
            (annotated_types.Le, "max", False),
            (annotated_types.Lt, "max", True),
        ):
            if isinstance(constraint, kind):
                bounds[key] = getattr(constraint, kind.__name__.lower())
                if is_open:
                    bounds[f"{key}_open"] = True
    for constraint in constraints:  # pydantic's Field(ge=...) groups its bounds
        for inner in getattr(constraint, "metadata", ()):
            bounds.update(_bounds((inner,)))
    return bounds


def _click_type(spec: FlagField) -> Any:
    flag, annotation = spec.flag, spec.annotation
    if typing.get_origin(annotation) is tuple:  # a repeatable flag: its items' type
        item, constraints = _unwrap_item(typing.get_args(annotation)[0])
        return _click_type(replace(spec, annotation=item, constraints=constraints))
    if flag.parse is not None:
        return str
    if flag.path or annotation is Path:
        return click.Path(path_type=Path, **flag.path)
    if typing.get_origin(annotation) is Literal:
        return click.Choice([str(v) for v in typing.get_args(annotation)])
    bounds = _bounds(spec.constraints)
    if annotation is int:
        return click.IntRange(**bounds) if bounds else int
    if annotation is float:
        return click.FloatRange(**bounds) if bounds else float
    return str


def _unwrap_item(annotation: Any) -> tuple[Any, tuple[Any, ...]]:
    if typing.get_origin(annotation) is typing.Annotated:
        item, *metadata = typing.get_args(annotation)
        return item, tuple(metadata)
    return annotation, ()


def _shown(default: Any) -> str:
    if isinstance(default, tuple):
        return ", ".join(map(str, default))
    return str(default)


def option(spec: FlagField, *, ranges: bool, default: Any = None) -> Callable[[F], F]:
    """The click option of one flag. ranges: click refuses numbers out of the model's bounds
    (else the model does, in its own words). default: the command's own, in place of the
    model's."""
    flag = spec.flag
    help_text = flag.help
    if flag.switch_off is not None or spec.annotation is bool:
        name = flag.switch_off or spec.name
        return click.option(name, spec.parameter, is_flag=True, default=None, help=help_text)
    shown = spec.default if default is None else default
    has_default = not spec.required and shown not in (None, (), "")
    if has_default and flag.load is None and flag.parse is None:
        help_text = f"{help_text}  [default: {_shown(shown)}]".strip()
    click_type = _click_type(spec)
    if not ranges and isinstance(click_type, click.IntRange | click.FloatRange):
        click_type = int if spec.annotation is int else float
    return click.option(
        spec.name,
        spec.parameter,
        type=click_type,
        default=default,
        required=spec.required,
        multiple=typing.get_origin(spec.annotation) is tuple,
        metavar=flag.metavar,
        help=help_text,
    )


def model_options(
    model: type[BaseModel], *, ranges: bool = True, defaults: Mapping[str, Any] | None = None
) -> Callable[[F], F]:
    """Decorate a click command with the flags of `model`; `defaults` by parameter name are
    the command's own (a run's iterations, say)."""
    chosen = defaults or {}

    def decorate(command: F) -> F:
        for spec in reversed(list(flag_fields(model))):
            default = chosen.get(spec.parameter)
            command = option(spec, ranges=ranges, default=default)(command)
        return command

    return decorate


class FlagError(click.ClickException):
    """A flag or a value the model refuses: one line on stderr naming the flag, exit code 2."""

    exit_code = 2

    def show(self, file: Any = None) -> None:
        click.echo(f"talkbots: error: {self.message}", err=True)


def _put(document: dict[str, Any], location: tuple[str, ...], value: Any) -> None:
    for name in location[:-1]:
        document = document.setdefault(name, {})
    document[location[-1]] = value


def _loaded(spec: FlagField, value: Any) -> Any:
    try:
        return spec.flag.load(value) if spec.flag.load is not None else value
    except ValueError as error:
        raise FlagError(str(error)) from error


def from_flags(model: type[Model], flags: dict[str, Any]) -> Model:
    """Pop the model's flags out of a command's keyword arguments and build the model; a
    refusal is a FlagError naming the flag."""
    document: dict[str, Any] = {}
    overrides: list[tuple[tuple[str, ...], Any]] = []
    specs = list(flag_fields(model))
    for spec in specs:
        value = flags.pop(spec.parameter, None)
        if value is None or value == ():
            continue
        if spec.flag.switch_off is not None:
            value = not value
        if spec.flag.parse is not None:
            try:
                parts = spec.flag.parse(value)
            except ValueError as error:
                raise FlagError(f"{spec.name}: {error}") from error
            for name, part in parts.items():
                overrides.append(((*spec.location[:-1], name), part))
            continue
        value = _loaded(spec, value)
        if spec.flag.load is not None and isinstance(value, BaseModel):
            _put(document, spec.location, value.model_dump())
            continue
        overrides.append((spec.location, value))
    for location, value in overrides:  # flags win over a loaded file's values
        _put(document, location, value)
    try:
        return model.model_validate(document, strict=False)
    except ValidationError as error:
        raise FlagError(describe(error, specs)) from error


LOG_LEVELS = ("DEBUG", "INFO", "WARNING", "ERROR")


class LazyGroup(click.Group):
    """A group whose commands named in `lazy` ("name": "module:attribute") are imported only
    when run or listed: a process's lean entry loads the code of the one command it runs (a
    robot of a troupe spent a twentieth of its start-up importing the population's robot)."""

    def __init__(self, *args: Any, lazy: Mapping[str, str], **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.lazy = dict(lazy)

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted({*super().list_commands(ctx), *self.lazy})

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        if cmd_name not in self.lazy:
            return super().get_command(ctx, cmd_name)
        return self.load(cmd_name)

    def load(self, cmd_name: str) -> click.Command:
        """Import a lazy command (a robot starter loads its robots' code so, before forking)."""
        module, attribute = self.lazy[cmd_name].split(":")
        command: click.Command = getattr(importlib.import_module(module), attribute)
        return command


def command_group(help_text: str, *, lazy: Mapping[str, str] | None = None) -> LazyGroup:
    """The `talkbots` group, with --log-level: the whole CLI and each process's lean entry
    (whose commands come `lazy`, see LazyGroup)."""
    import logging
    import sys

    @click.group(
        cls=LazyGroup,
        lazy=lazy or {},
        context_settings={"help_option_names": ["-h", "--help"]},
        help=help_text,
    )
    @click.option(
        "--log-level",
        default="WARNING",
        show_default=True,
        type=click.Choice(LOG_LEVELS, case_sensitive=False),
    )
    def group(log_level: str) -> None:
        logging.basicConfig(
            level=log_level.upper(),
            format="%(asctime)s %(levelname)s %(name)s %(message)s",
            stream=sys.stderr,
        )

    return group
