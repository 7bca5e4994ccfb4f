"""What the world collects of each robot for the summary: its latest table and radio counters
(a final one wins over a periodic one), the words a follower misheard, and what they make."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from typing import Any

from schemas.messages import RadioStats, Status, TableSnapshot
from schemas.settings import GameSettings
from world.lexicon import lexicon_from_tables, snapshot_tables

#: The fields of a RadioStats message that are its envelope, not the link's counts.
ENVELOPE = {"kind", "schema_version", "run", "robot", "sender", "final", "iteration"}


def newer(candidate: TableSnapshot | RadioStats, held: TableSnapshot | RadioStats | None) -> bool:
    """Whether a snapshot should replace the one held: a final one wins, then the later."""
    if held is None:
        return True
    return (candidate.final, candidate.iteration) >= (held.final, held.iteration)


@dataclass
class Finals:
    expected: list[str]
    tables: dict[str, TableSnapshot] = field(default_factory=dict)
    radio_stats: dict[str, RadioStats] = field(default_factory=dict)
    #: Words a follower decoded as another word than the leader said (corruption).
    misheard: Counter[str] = field(default_factory=Counter)

    def take_table(self, snapshot: TableSnapshot) -> None:
        # Periodic snapshots travel at a lower priority than the final one and can arrive
        # after it: never let them replace it.
        if newer(snapshot, self.tables.get(snapshot.robot)):
            self.tables[snapshot.robot] = snapshot

    def take_radio_stats(self, stats: RadioStats) -> None:
        if newer(stats, self.radio_stats.get(stats.robot)):
            self.radio_stats[stats.robot] = stats

    def count_misheard(self, said: int | None, heard: dict[str, int | None]) -> None:
        if said is None:
            return
        for robot_id, word in heard.items():
            if word is not None and word != said:
                self.misheard[robot_id] += 1

    def complete(self, robot_id: str, statuses: dict[str, Status]) -> bool:
        """The robot's final table, its stopping status and (a follower) its final radio
        counters are in."""
        table, status = self.tables.get(robot_id), statuses.get(robot_id)
        stats = self.radio_stats.get(robot_id)
        if table is None or not table.final or status is None or status.state != "stopping":
            return False
        # The leader (robot 0, the first expected) hears no radio.
        return robot_id == self.expected[0] or (stats is not None and stats.final)

    def missing_tables(self) -> list[str]:
        return [r for r in self.expected if r not in self.tables or not self.tables[r].final]

    def radio_links(self) -> list[dict[str, Any]]:
        """summary.json's radio.links: one object per sender -> receiver pair."""
        links = []
        for robot_id in self.expected[1:]:
            stats = self.radio_stats.get(robot_id)
            entry: dict[str, Any] = {"sender": self.expected[0], "receiver": robot_id}
            if stats is not None:
                entry.update(stats.model_dump(exclude=ENVELOPE))
            entry["words_misheard"] = self.misheard[robot_id]
            entry["final"] = stats is not None and stats.final
            links.append(entry)
        return links

    def lexicon(self, settings: GameSettings) -> dict[str, Any] | None:
        leader = self.tables.get(self.expected[0])
        followers = {r: self.tables.get(r) for r in self.expected[1:]}
        if leader is None or any(f is None for f in followers.values()):
            return None
        return lexicon_from_tables(
            settings,
            leader=snapshot_tables(leader),
            word_map=leader.word_map,
            followers={r: snapshot_tables(f) for r, f in followers.items() if f is not None},
        )
