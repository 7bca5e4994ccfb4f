"""The game flags shared by `run` and `sweep`, and turning them into GameSettings."""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import click
from pydantic import ValidationError

from schemas.radio import RadioFaults, RadioSettings, load_radio_config
from schemas.settings import SCENARIOS, GameSettings, LearnerSettings, Task, load_task

F = TypeVar("F", bound=Callable[..., Any])

LEARNER_CHOICES = [
    "ie",
    "ie-stay",
    "ie-forget",
    "ucb1",
    "thompson",
    "sweep",
    "holistic",
    "compositional",
]


class SettingsError(click.ClickException):
    """Bad settings: one line on stderr naming the field, exit code 2."""

    exit_code = 2

    def show(self, file: Any = None) -> None:
        click.echo(f"talkbots: error: {self.message}", err=True)


def game_options(*, default_iterations: int) -> Callable[[F], F]:
    def decorate(command: F) -> F:
        options = [
            click.option(
                "--robots",
                type=int,
                default=2,
                show_default=True,
                help="Troupe size: one leader and robots-1 followers.",
            ),
            click.option(
                "--words", type=int, default=None, help="Vocabulary size V (default: cues)."
            ),
            click.option(
                "--cues", type=int, default=None, help="Number of cues K (default: words)."
            ),
            click.option(
                "--actions",
                type=int,
                default=None,
                help="Actions per robot A (default: max(2, cues)).",
            ),
            click.option(
                "--leader",
                type=click.Choice(["pair", "bound"]),
                default="pair",
                show_default=True,
                help="pair: learn (action, word) per cue; bound: word tied to action.",
            ),
            click.option(
                "--learner", type=click.Choice(LEARNER_CHOICES), default="ie", show_default=True
            ),
            click.option(
                "--formula",
                type=click.Choice(["wilson", "printed"]),
                default="wilson",
                show_default=True,
                help="IE bound's denominator: 1+z^2/n or the paper's 1+z^2/(2n).",
            ),
            click.option("--z", "z", type=float, default=1.96, show_default=True),
            click.option(
                "--forgetting",
                type=float,
                default=0.8,
                show_default=True,
                help="ie-forget's fading factor per update.",
            ),
            click.option(
                "--task",
                "task_file",
                type=click.Path(path_type=Path),
                default=None,
                help="Task TOML: appropriate = [[leader, follower...], ...] per cue.",
            ),
            click.option(
                "--task-change-at",
                type=int,
                default=None,
                help="Change to --new-task after this iteration.",
            ),
            click.option(
                "--new-task", "new_task_file", type=click.Path(path_type=Path), default=None
            ),
            click.option("--iterations", type=int, default=default_iterations, show_default=True),
            *radio_options(),
            click.option(
                "--scenario",
                type=click.Choice(list(SCENARIOS)),
                default="paper",
                show_default=True,
                help="See `talkbots scenarios`.",
            ),
            click.option(
                "--no-context",
                "no_context",
                is_flag=True,
                help="Followers ignore the context their scenario offers.",
            ),
            click.option(
                "--sensor-noise",
                type=click.FloatRange(0.0, 1.0),
                default=0.0,
                show_default=True,
                help="Std of Gaussian noise on light and heat.",
            ),
            click.option(
                "--verbs", type=int, default=None, help="Compositional: motions (default 3)."
            ),
            click.option(
                "--modifiers", type=int, default=None, help="Compositional: speeds (default 2)."
            ),
            click.option(
                "--held-out",
                type=int,
                default=0,
                show_default=True,
                help="Compositional: verb x modifier combinations never cued while learning.",
            ),
        ]
        for option in reversed(options):
            command = option(command)
        return command

    return decorate


RADIO_FIELDS = ("drop", "late", "corrupt", "duplicate", "reorder")
RADIO_FLAGS = (*(f"radio_{name}" for name in RADIO_FIELDS), "radio_burst", "radio_config")


def radio_options() -> list[Callable[[F], F]]:
    probability = click.FloatRange(0.0, 1.0)
    helps = {
        "drop": "Chance each 4-bit radio packet is lost.",
        "late": "Chance a packet arrives after its word's reassembly window.",
        "corrupt": "Chance one bit of a packet flips.",
        "duplicate": "Chance a packet arrives twice.",
        "reorder": "Chance a transmission's packets arrive shuffled.",
    }
    options: list[Callable[[F], F]] = [
        click.option(
            f"--radio-{name}", f"radio_{name}", type=probability, default=None, help=helps[name]
        )
        for name in RADIO_FIELDS
    ]
    options.append(
        click.option(
            "--radio-burst",
            "radio_burst",
            default=None,
            metavar="ENTER,LEAVE",
            help="Gilbert-Elliott bursts: chance per packet of entering and of leaving a burst, "
            "in which every packet is lost.",
        )
    )
    options.append(
        click.option(
            "--radio-config",
            "radio_config",
            type=click.Path(path_type=Path),
            default=None,
            help='TOML: fault fields for every link, and [links."leader->f1"] overrides.',
        )
    )
    return options


def build_radio(flags: dict[str, Any]) -> RadioSettings:
    radio = RadioSettings()
    if flags["radio_config"] is not None:
        try:
            radio = load_radio_config(flags["radio_config"])
        except ValueError as error:
            raise SettingsError(str(error)) from error
    overrides: dict[str, float] = {
        name: flags[f"radio_{name}"] for name in RADIO_FIELDS if flags[f"radio_{name}"] is not None
    }
    if flags["radio_burst"] is not None:
        try:
            enter, leave = (float(part) for part in flags["radio_burst"].split(","))
        except ValueError as error:
            raise SettingsError(
                f"--radio-burst: expected ENTER,LEAVE probabilities, got {flags['radio_burst']!r}"
            ) from error
        overrides.update(burst_enter=enter, burst_leave=leave)
    if not overrides:
        return radio
    default = RadioFaults.model_validate({**radio.default.model_dump(), **overrides})
    return radio.model_copy(update={"default": default})


def _load_task(path: Path | None) -> Task | None:
    if path is None:
        return None
    try:
        return load_task(path)
    except ValueError as error:
        raise SettingsError(str(error)) from error


def describe_validation_error(error: ValidationError) -> str:
    first = error.errors()[0]
    message = str(first["msg"]).removeprefix("Value error, ")
    location = ".".join(str(part) for part in first["loc"])
    return f"{location}: {message}" if location else message


def build_settings(*, seed: int = 0, **flags: Any) -> GameSettings:
    try:
        learner = LearnerSettings(
            name=flags["learner"],
            z=flags["z"],
            formula=flags["formula"],
            forgetting=flags["forgetting"],
        )
        return GameSettings(
            robots=flags["robots"],
            cues=flags["cues"],
            words=flags["words"],
            actions=flags["actions"],
            leader=flags["leader"],
            learner=learner,
            task=_load_task(flags["task_file"]),
            task_change_at=flags["task_change_at"],
            new_task=_load_task(flags["new_task_file"]),
            seed=seed,
            iterations=flags["iterations"],
            radio=build_radio(flags),
            scenario=flags["scenario"],
            context=not flags["no_context"],
            sensor_noise=flags["sensor_noise"],
            verbs=flags["verbs"],
            modifiers=flags["modifiers"],
            held_out=flags["held_out"],
        )
    except ValidationError as error:
        raise SettingsError(describe_validation_error(error)) from error


def pass_settings(command: F) -> F:
    """Replace the game flags of `command` by one `settings` argument (seed from --seed)."""

    @functools.wraps(command)
    def wrapper(**kwargs: Any) -> Any:
        names = (
            "robots",
            "words",
            "cues",
            "actions",
            "leader",
            "learner",
            "formula",
            "z",
            "forgetting",
            "task_file",
            "task_change_at",
            "new_task_file",
            "iterations",
            *RADIO_FLAGS,
            "scenario",
            "no_context",
            "sensor_noise",
            "verbs",
            "modifiers",
            "held_out",
        )
        flags = {name: kwargs.pop(name) for name in names}
        kwargs["settings"] = build_settings(seed=kwargs.get("seed") or 0, **flags)
        return command(**kwargs)

    return wrapper  # type: ignore[return-value]
