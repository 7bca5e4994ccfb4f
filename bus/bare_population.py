"""A bare zenoh population with the hops of talkbots' pair games, for `talkbots bench`.

Arenas and robots are all clients of one router, as a talkbots population is. Each round an
arena pairs the robots it holds (a new pairing every round), and for every game: arena ->
speaker and arena -> hearer (their turns), speaker -> hearer (the word), speaker -> arena and
hearer -> arena (their actions), a hearer acting once it has both its turn and the word. The
arena starts its next round once every action of this one is in, and never waits for other
arenas. These are the five messages a talkbots pair game sends, with the zenoh configuration
and publisher settings talkbots uses, but raw bytes: no validation, no learning, no
migration, no log. It is the floor a distributed population is measured against.
"""

from __future__ import annotations

import argparse
import json
import random
import threading
import time

import zenoh

from bus.bare_chain import wait_for_robots
from bus.session import publisher_qos
from bus.transport import zenoh_config
from schemas.transport import TransportSettings

PREFIX = "talkbots-bench-population"
WARM_UP_ROUNDS = 20
SPEAKER, HEARER = 0, 1


def members(arena: int, *, robots: int, arenas: int) -> list[int]:
    return [robot for robot in range(robots) if robot % arenas == arena]


def pairs(held: list[int], round_: int) -> list[tuple[int, int]]:
    """(speaker, hearer) pairs of a round: the robots held in an order drawn from the round
    (new partners every round, as a population's), split in pairs; one sits out of an odd
    number."""
    order = random.Random(round_).sample(held, len(held))
    return [(order[i], order[i + 1]) for i in range(0, len(order) - 1, 2)]


def turn_payload(round_: int, role: int, partner: int) -> bytes:
    return (
        round_.to_bytes(4, "little", signed=True) + bytes((role,)) + partner.to_bytes(2, "little")
    )


def run_arena(
    transport: TransportSettings, *, arena: int, robots: int, arenas: int, rounds: int
) -> dict[str, float]:
    held = members(arena, robots=robots, arenas=arenas)
    lock = threading.Lock()
    all_in = threading.Event()
    awaited: set[int] = set()

    def on_action(sample: zenoh.Sample) -> None:
        robot = int(str(sample.key_expr).rsplit("/", 1)[1])
        with lock:
            awaited.discard(robot)
            if not awaited:
                all_in.set()

    qos = publisher_qos(lossy=False)
    with zenoh.open(zenoh_config(transport)) as session:
        session.declare_subscriber(f"{PREFIX}/action/{arena}/*", on_action)
        who = f"bench population: arena {arena}"
        wait_for_robots(session, f"{PREFIX}/alive/*", robots, who=who)
        turns = {r: session.declare_publisher(f"{PREFIX}/turn/{r}", **qos) for r in held}

        def play(round_: int, timeout_secs: float) -> int | None:
            """The round's number of games, once every action is in; None if not in time."""
            games = pairs(held, round_)
            with lock:
                awaited.clear()
                awaited.update(robot for game in games for robot in game)
                all_in.clear()
            for speaker, hearer in games:
                turns[speaker].put(turn_payload(round_, SPEAKER, hearer))
                turns[hearer].put(turn_payload(round_, HEARER, speaker))
            return len(games) if not games or all_in.wait(timeout_secs) else None

        for round_ in range(-WARM_UP_ROUNDS, 0):
            if play(round_, 10.0) is None:
                raise SystemExit(f"bench population: arena {arena}: warm-up round timed out")
        games = 0
        cpu_started, started = time.process_time(), time.perf_counter()
        for round_ in range(rounds):
            played = play(round_, 10.0)
            if played is None:
                raise SystemExit(f"bench population: arena {arena}: round {round_} timed out")
            games += played
        wall, cpu = time.perf_counter() - started, time.process_time() - cpu_started
        session.put(f"{PREFIX}/done/{arena}", b"")
    return {
        "games": games,
        "wall_seconds": wall,
        "arena_cpu_us_per_game": 1e6 * cpu / max(games, 1),
    }


def run_robot(transport: TransportSettings, *, index: int, arenas: int) -> None:
    qos = publisher_qos(lossy=False)
    arena = index % arenas
    lock = threading.Lock()
    done: set[str] = set()
    finished = threading.Event()
    #: Per round: the turn (a hearer's) or the word, whichever came first.
    pending: dict[int, bytes | None] = {}
    with zenoh.open(zenoh_config(transport)) as session:
        action = session.declare_publisher(f"{PREFIX}/action/{arena}/{index}", **qos)
        words: dict[int, zenoh.Publisher] = {}

        def word_to(hearer: int) -> zenoh.Publisher:
            if hearer not in words:
                words[hearer] = session.declare_publisher(f"{PREFIX}/word/{hearer}", **qos)
            return words[hearer]

        def on_turn(sample: zenoh.Sample) -> None:
            payload = sample.payload.to_bytes()
            round_bytes, role = payload[:4], payload[4]
            if role == SPEAKER:
                word_to(int.from_bytes(payload[5:7], "little")).put(round_bytes)
                action.put(round_bytes)
                return
            hearing(int.from_bytes(round_bytes, "little", signed=True), round_bytes)

        def on_word(sample: zenoh.Sample) -> None:
            round_bytes = sample.payload.to_bytes()
            hearing(int.from_bytes(round_bytes, "little", signed=True), round_bytes)

        def hearing(round_: int, round_bytes: bytes) -> None:
            """A hearer acts on the second of its turn and the word, in either order."""
            with lock:
                if round_ not in pending:
                    pending[round_] = None
                    return
                del pending[round_]
            action.put(round_bytes)

        def on_done(sample: zenoh.Sample) -> None:
            done.add(str(sample.key_expr))
            if len(done) >= arenas:
                finished.set()

        session.declare_subscriber(f"{PREFIX}/turn/{index}", on_turn)
        session.declare_subscriber(f"{PREFIX}/word/{index}", on_word)
        session.declare_subscriber(f"{PREFIX}/done/*", on_done)
        session.liveliness().declare_token(f"{PREFIX}/alive/{index}")
        finished.wait(300)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("role", choices=["arena", "robot"])
    parser.add_argument("--endpoint", required=True, help="The router's endpoint.")
    parser.add_argument("--robots", type=int, default=32)
    parser.add_argument("--arenas", type=int, default=4)
    parser.add_argument("--rounds", type=int, default=1000)
    parser.add_argument("--index", type=int, default=0)
    args = parser.parse_args()
    client = TransportSettings(mode="client", connect=(args.endpoint,))
    if args.role == "arena":
        figures = run_arena(
            client, arena=args.index, robots=args.robots, arenas=args.arenas, rounds=args.rounds
        )
        print(json.dumps(figures), flush=True)
    else:
        run_robot(client, index=args.index, arenas=args.arenas)


if __name__ == "__main__":
    main()
