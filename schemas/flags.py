"""A model's command-line flags, declared once on its fields: which fields are flags, what
they are called, and the argv that rebuilds a model in a child process.

A field becomes a flag when its annotation carries a `Flag`. A nested model's flags are its
fields' flags. The click options and the parsing of a command's flags are in
schemas.command_line; this module imports no command-line library, so that the pure cores,
which read the settings, stay free of one.
"""

from __future__ import annotations

import types
import typing
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

from pydantic import BaseModel, ValidationError

#: Click parameter names of nested fields join the field names with this.
SEPARATOR = "__"


@dataclass(frozen=True)
class Flag:
    """How a field appears on the command line.

    name: the flag (default `--field-name`). switch_off: a bool defaulting to True is turned off
    by this flag instead. path: click.Path keyword arguments. load: turns the flag's value
    (a path, say) into the field's value, raising ValueError with a one-line reason. parse and
    show: a flag that stands for several sibling fields (parse: text -> {field: value}, show:
    the model -> text, or None when they are at their defaults).
    """

    name: str | None = None
    help: str = ""
    metavar: str | None = None
    switch_off: str | None = None
    path: Mapping[str, bool] = field(default_factory=dict)
    load: Callable[[Any], Any] | None = None
    parse: Callable[[str], dict[str, Any]] | None = None
    show: Callable[[Any], str | None] | None = None


def secure_flag(help_text: str) -> Flag:
    """--secure DIR: a `talkbots secure init` folder."""
    return Flag(
        "--secure", metavar="DIR", path={"exists": True, "file_okay": False}, help=help_text
    )


@dataclass(frozen=True)
class FlagField:
    """One flag of a (possibly nested) model: where its value goes and how it is declared."""

    location: tuple[str, ...]
    flag: Flag
    annotation: Any
    constraints: tuple[Any, ...]
    default: Any
    required: bool

    @property
    def name(self) -> str:
        return self.flag.name or "--" + self.location[-1].replace("_", "-")

    @property
    def parameter(self) -> str:
        return SEPARATOR.join(self.location)


def _unwrap(annotation: Any) -> tuple[Any, tuple[Any, ...], bool]:
    """The annotation without Annotated and None: (type, metadata, optional)."""
    metadata: list[Any] = []
    optional = False
    while True:
        origin = typing.get_origin(annotation)
        if origin is typing.Annotated:
            annotation, *extra = typing.get_args(annotation)
            metadata.extend(extra)
        elif origin in (typing.Union, types.UnionType):
            members = [a for a in typing.get_args(annotation) if a is not type(None)]
            optional = optional or len(members) < len(typing.get_args(annotation))
            if len(members) != 1:
                return annotation, tuple(metadata), optional
            annotation = members[0]
        else:
            return annotation, tuple(metadata), optional


def flag_fields(model: type[BaseModel], prefix: tuple[str, ...] = ()) -> Iterator[FlagField]:
    """The flags of a model in the order of its fields, but for a nested model without a flag
    of its own (a process's transport, say): its flags come after its parent's own."""
    later: list[tuple[str, type[BaseModel]]] = []
    for name, info in model.model_fields.items():
        annotation, metadata, _ = _unwrap(info.annotation)
        metadata = (*info.metadata, *metadata)
        flag = next((m for m in metadata if isinstance(m, Flag)), None)
        nested = isinstance(annotation, type) and issubclass(annotation, BaseModel)
        if flag is not None:
            yield FlagField(
                (*prefix, name),
                flag,
                annotation,
                metadata,
                info.get_default(call_default_factory=True),
                info.is_required(),
            )
        if nested and flag is None:
            later.append((name, annotation))
        elif nested:
            yield from flag_fields(annotation, (*prefix, name))
    for name, nested_model in later:
        yield from flag_fields(nested_model, (*prefix, name))


def describe(error: ValidationError, specs: list[FlagField] | None = None) -> str:
    """The first error in one line, naming the flag behind the field where there is one."""
    first = error.errors()[0]
    message = str(first["msg"]).removeprefix("Value error, ")
    location = tuple(str(part) for part in first["loc"])
    by_location = {spec.location: spec.name for spec in specs or ()}
    if location in by_location:
        return f"{by_location[location].removeprefix('--')}: {message}"
    where = ".".join(location)
    return f"{where}: {message}" if where else message


def _value(instance: BaseModel, location: tuple[str, ...]) -> Any:
    value: Any = instance
    for name in location:
        value = getattr(value, name)
    return value


def to_argv(instance: BaseModel) -> list[str]:
    """The flags that rebuild `instance` in a child process: those that differ from defaults."""
    arguments: list[str] = []
    for spec in flag_fields(type(instance)):
        value = _value(instance, spec.location)
        if spec.flag.show is not None:
            parent = _value(instance, spec.location[:-1])
            text = spec.flag.show(parent)
            if text is not None:
                arguments += [spec.name, text]
            continue
        if spec.flag.load is not None or value == spec.default:
            continue
        if spec.flag.switch_off is not None:
            arguments.append(spec.flag.switch_off)
        elif spec.annotation is bool:
            arguments.append(spec.name)
        elif isinstance(value, tuple):
            arguments += [part for item in value for part in (spec.name, str(item))]
        elif value is not None:
            arguments += [spec.name, repr(value) if isinstance(value, float) else str(value)]
    return arguments
