"""The language as it forms: a timeline with a row per cue (what the leader did and said when
it came up) and a row per follower and word (what the follower did when it heard the word),
coloured by action, so rows that agree share a colour; the convergence iteration and a task
change are marked across it. It is redrawn whole, a few times a second, over bins: however
long the run, it costs the viewer the same."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import rerun as rr

from deploy.watch.arena_view import WALL_COLOUR, Colour, palette_colour
from deploy.watch.iteration_view import IterationView
from schemas.settings import GameSettings

PATH = "lexicon"
WIDTH = 100.0
ROW_SPACING = 6.0
BINS = 200
#: The rows' names sit this far left of the timeline.
NAME_MARGIN = 12.0
#: A span narrower than this share of the width is drawn but not labelled.
LABELLED_SHARE = 0.12
CONVERGED_COLOUR: Colour = (20, 110, 40)
TASK_CHANGE_COLOUR: Colour = (170, 30, 30)


@dataclass
class TimelineRow:
    """The iterations at which the row's choice changed, and what to: a bin shows the latest
    change before its end, which is the latest choice (keeping every iteration's grew with
    the run, in memory and in the time to draw it)."""

    name: str
    iterations: list[int] = field(default_factory=list)
    choices: list[str] = field(default_factory=list)
    actions: list[int] = field(default_factory=list)

    def add(self, iteration: int, choice: str, action: int) -> None:
        if self.choices and self.choices[-1] == choice:
            return
        self.iterations.append(iteration)
        self.choices.append(choice)
        self.actions.append(action)

    def spans(self, last: int) -> list[tuple[int, int, int]]:
        """(first bin, end bin, event index) of each run of bins with one choice; a bin with
        no event keeps the choice before it (the robot's behaviour lasts until it changes)."""
        if not self.iterations:
            return []
        edges = np.linspace(1, last + 1, BINS + 1)
        # The last event at or before each bin's end.
        latest = np.searchsorted(self.iterations, edges[1:], side="left") - 1
        first_bin = int(np.searchsorted(edges[1:], self.iterations[0], side="right"))
        runs: list[tuple[int, int, int]] = []
        for b in range(first_bin, BINS):
            event = int(latest[b])
            if runs and self.choices[runs[-1][2]] == self.choices[event]:
                runs[-1] = (runs[-1][0], b + 1, runs[-1][2])
            else:
                runs.append((b, b + 1, event))
        return runs


class LexiconTimeline:
    def __init__(self, settings: GameSettings) -> None:
        self.settings = settings
        ids = settings.robot_ids
        self.leader, self.followers = ids[0], ids[1:]
        self.cue_rows = [TimelineRow(f"cue {c}") for c in range(settings.n_cues)]
        # Labelled once: every iteration adds an event.
        self.action_labels = [settings.action_label(a) for a in range(settings.n_actions)]
        self.word_labels = words = [settings.word_label(w) for w in range(settings.n_words)]
        self.word_rows = {
            (f, w): TimelineRow(f"{f} hears {words[w]}")
            for f in self.followers
            for w in range(settings.n_words)
        }
        self.last = 0

    # Out of range (a robot of another program may say so): numbered, not named.
    def action_label(self, action: int) -> str:
        labels = self.action_labels
        return labels[action] if action < len(labels) else f"action-{action}"

    def word_label(self, word: int) -> str:
        labels = self.word_labels
        return labels[word] if word < len(labels) else f"w{word}"

    @property
    def rows(self) -> list[TimelineRow]:
        return [*self.cue_rows, *self.word_rows.values()]

    def observe(self, view: IterationView) -> None:
        self.last = view.iteration
        action = view.actions.get(self.leader)
        if action is not None and view.word is not None and view.cue < len(self.cue_rows):
            choice = f"{self.action_label(action)}/{self.word_label(view.word)}"
            self.cue_rows[view.cue].add(view.iteration, choice, action)
        for follower, heard in view.heard.items():
            acted = view.actions.get(follower)
            row = self.word_rows.get((follower, heard)) if heard is not None else None
            if row is not None and acted is not None:
                row.add(view.iteration, self.action_label(acted), acted)

    def log(self, rec: rr.RecordingStream, *, converged: int | None) -> None:
        """Redraw the timeline as it stands, at the current iteration, as one message."""
        last = max(self.last, 1)
        bin_width = WIDTH / BINS
        strips: list[list[list[float]]] = []
        colours: list[Colour] = []
        labels: list[str] = []
        points, names = [], []
        for index, row in enumerate(self.rows):
            y = index * ROW_SPACING  # the view's y grows downwards: the first row on top
            names.append(row.name)
            points.append([-NAME_MARGIN, y])
            for start, end, event in row.spans(last):
                strips.append([[start * bin_width, y], [end * bin_width, y]])
                colours.append(palette_colour(row.actions[event]))
                wide = (end - start) / BINS >= LABELLED_SHARE
                labels.append(row.choices[event] if wide else "")
        radii = [ROW_SPACING * 0.3] * len(strips)
        bottom = len(self.rows) * ROW_SPACING
        marks = []
        if converged is not None:
            marks.append((converged, f"converged at {converged}", CONVERGED_COLOUR))
        change = self.settings.task_change_at
        if change is not None and last > change:
            marks.append((change, f"task changed at {change}", TASK_CHANGE_COLOUR))
        for iteration, text, colour in marks:
            x = (iteration - 1) / last * WIDTH
            strips.append([[x, -ROW_SPACING / 2], [x, bottom]])
            colours.append(colour)
            labels.append(text)
            radii.append(0.3)
        points += [[0.0, bottom], [WIDTH, bottom]]
        names += ["iteration 1", f"iteration {last}"]
        rec.log(
            PATH,
            rr.LineStrips2D(strips, colors=colours, labels=labels, radii=radii),
            rr.Points2D(points, labels=names, colors=[WALL_COLOUR], radii=0.01),
        )


def radio_line(view: IterationView, labels: LexiconTimeline) -> str:
    """An iteration's radio log line: what the leader said, each follower heard and did."""
    word, action = labels.word_label, labels.action_label
    said = "nothing" if view.word is None else word(view.word)
    heard = ", ".join(
        f"{r} heard {'nothing' if w is None else word(w)}" for r, w in view.heard.items()
    )
    acts = ", ".join(f"{r} {'-' if a is None else action(a)}" for r, a in view.actions.items())
    sign = "+" if view.reinforcement else "-"
    return f"it {view.iteration}: cue {view.cue}, leader said {said}; {heard}; {acts}; {sign}"
