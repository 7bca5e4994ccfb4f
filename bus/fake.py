"""An in-memory bus with the ZenohBus interface, for testing node logic without a network.

Delivery is synchronous, as zenoh's is inside one session: a send runs the matching callbacks
before it returns. Payloads still go through JSON and validation, so nodes see exactly what a
real bus would hand them. tests/contract checks it against the real bus.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from bus.port import BusCounters, Decoder, M, Sender
from schemas.messages import Message


def key_matches(expression: str, key: str) -> bool:
    """Whether a concrete key lies in a key expression with `*` (one chunk) and `**` (any)."""

    def match(pattern: list[str], chunks: list[str]) -> bool:
        if not pattern:
            return not chunks
        head, rest = pattern[0], pattern[1:]
        if head == "**":
            return any(match(rest, chunks[i:]) for i in range(len(chunks) + 1))
        if not chunks:
            return False
        return (head == "*" or head == chunks[0]) and match(rest, chunks[1:])

    return match(expression.split("/"), key.split("/"))


@dataclass
class FakeNetwork:
    """What every FakeBus on one simulated network shares."""

    subscriptions: list[tuple[str, Callable[[str, bytes], None]]] = field(default_factory=list)
    tokens: dict[str, FakeBus] = field(default_factory=dict)
    watchers: list[tuple[str, Callable[[str, bool], None]]] = field(default_factory=list)

    def deliver(self, key: str, payload: bytes) -> None:
        for expression, callback in list(self.subscriptions):
            if key_matches(expression, key):
                callback(key, payload)

    def raw_put(self, key: str, payload: bytes) -> None:
        """Put bytes on the network as an outside (possibly hostile) program would."""
        self.deliver(key, payload)


@dataclass
class FakeSender:
    key: str
    network: FakeNetwork
    counters: BusCounters

    def __call__(self, message: Message, /) -> None:
        self.network.deliver(self.key, message.model_dump_json().encode())
        self.counters.count_sent(message.kind)  # type: ignore[attr-defined]

    def listened(self) -> bool:
        return any(key_matches(e, self.key) for e, _ in self.network.subscriptions)


class FakeBus:
    def __init__(self, network: FakeNetwork | None = None, *, strict: bool = False) -> None:
        self.network = network or FakeNetwork()
        self.counters = BusCounters(strict=strict)
        self._subscriptions: list[tuple[str, Callable[[str, bytes], None]]] = []
        self._watchers: list[tuple[str, Callable[[str, bool], None]]] = []

    def __enter__(self) -> FakeBus:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def sender(self, key: str, *, lossy: bool = False) -> Sender:
        return FakeSender(key, self.network, self.counters)

    def put_raw(self, key: str, payload: bytes) -> None:
        self.network.deliver(key, payload)

    def subscribe(self, key: str, model: type[M], callback: Callable[[M], None]) -> None:
        decode = Decoder(self.counters, model)

        def on_payload(actual_key: str, payload: bytes) -> None:
            message = decode(payload, lambda: actual_key)
            if message is not None:
                callback(message)

        entry = (key, on_payload)
        self._subscriptions.append(entry)
        self.network.subscriptions.append(entry)

    def declare_presence(self, key: str) -> None:
        self.network.tokens[key] = self
        for expression, callback in list(self.network.watchers):
            if key_matches(expression, key):
                callback(key, True)

    def watch_presence(self, key: str, callback: Callable[[str, bool], None]) -> None:
        entry = (key, callback)
        self._watchers.append(entry)
        self.network.watchers.append(entry)
        for token in list(self.network.tokens):
            if key_matches(key, token):
                callback(token, True)

    def close(self) -> None:
        for entry in self._subscriptions:
            self.network.subscriptions.remove(entry)
        for watcher in self._watchers:
            self.network.watchers.remove(watcher)
        self._subscriptions, self._watchers = [], []
        mine = [key for key, owner in self.network.tokens.items() if owner is self]
        for key in mine:
            del self.network.tokens[key]
            for expression, callback in list(self.network.watchers):
                if key_matches(expression, key):
                    callback(key, False)
