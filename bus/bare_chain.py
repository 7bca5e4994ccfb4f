"""A bare zenoh chain with the hops of one talkbots iteration, for `talkbots bench`.

world -> the leader (its turn, with the cue) and the followers (their turn, one put fanned
out, as talkbots sends it when the game uses no readings), leader -> followers (the word, one
put fanned out), every robot -> world (its action), a follower acting once it has both its turn
and the word: the hops and message count of an iteration, with the zenoh configuration and
publisher settings talkbots uses, but raw bytes, no validation, no learning, no physics. It is
the floor our distributed iteration is measured against.
"""

from __future__ import annotations

import argparse
import json
import statistics
import threading
import time

import zenoh

from bus.session import publisher_qos
from bus.transport import zenoh_config
from schemas.transport import TransportSettings

PREFIX = "talkbots-bench"
WARM_UP_ITERATIONS = 20


def wait_for_robots(session: zenoh.Session, alive: str, robots: int, *, who: str) -> None:
    """Watch the robots' liveliness tokens on `alive`, say so on stdout, and wait until all
    `robots` are present (SystemExit after 60 s)."""
    ready = threading.Event()
    present: set[str] = set()

    def on_alive(sample: zenoh.Sample) -> None:
        present.add(str(sample.key_expr))
        if len(present) >= robots:
            ready.set()

    session.liveliness().declare_subscriber(alive, on_alive, history=True)
    # Through a router, tokens of robots that came before this subscriber were not always
    # seen (every other run of two robots): the robots start once this line is out.
    print(json.dumps({"subscribed": True}), flush=True)
    if not ready.wait(60):
        raise SystemExit(f"{who}: robots did not come")


def run_world(
    transport: TransportSettings, *, robots: int, iterations: int, pace_hz: float | None = None
) -> dict[str, float]:
    """The world's side; pace_hz: begin the timed iterations at most this often (the chain
    otherwise runs as fast as it goes), to see what zenoh costs a robot at another rate."""
    arrived = threading.Event()
    count = [0]
    lock = threading.Lock()

    def on_action(sample: zenoh.Sample) -> None:
        with lock:
            count[0] += 1
            if count[0] == robots:
                arrived.set()

    with zenoh.open(zenoh_config(transport)) as session:
        session.declare_subscriber(f"{PREFIX}/action/*", on_action)
        wait_for_robots(session, f"{PREFIX}/alive/*", robots, who="bench chain")
        qos = publisher_qos(lossy=False)
        turns = [session.declare_publisher(f"{PREFIX}/turn/{key}", **qos) for key in ("0", "all")]

        def one_iteration(iteration: int, timeout_secs: float) -> bool:
            with lock:
                count[0] = 0
                arrived.clear()
            payload = iteration.to_bytes(4, "little", signed=True)
            for turn in turns:
                turn.put(payload)
            return arrived.wait(timeout_secs)

        # Warm-up, untimed: peers that joined last may not have met each other yet (the
        # leader's words reach a follower only once they are directly connected).
        deadline = time.monotonic() + 60
        while not all(one_iteration(-1 - i, 1.0) for i in range(WARM_UP_ITERATIONS)):
            if time.monotonic() > deadline:
                raise SystemExit("bench chain: the troupe never completed an iteration")
        latencies = []
        cpu_started = time.process_time()
        started = time.perf_counter()
        for iteration in range(iterations):
            if pace_hz:
                # Pacing a benchmark, not waiting for an event: the next iteration's slot.
                time.sleep(max(0.0, started + iteration / pace_hz - time.perf_counter()))
            begun = time.perf_counter()
            if not one_iteration(iteration, 10.0):
                raise SystemExit(f"bench chain: iteration {iteration} timed out")
            latencies.append(time.perf_counter() - begun)
        wall = time.perf_counter() - started
        cpu = time.process_time() - cpu_started
        session.put(f"{PREFIX}/stop", b"")
    latencies.sort()
    return {
        "iterations_per_second": iterations / wall,
        "latency_p50_ms": 1000 * statistics.median(latencies),
        "latency_p99_ms": 1000 * latencies[int(0.99 * (len(latencies) - 1))],
        "world_cpu_us_per_iteration": 1e6 * cpu / iterations,
    }


def run_robot(transport: TransportSettings, *, index: int) -> None:
    stop = threading.Event()
    qos = publisher_qos(lossy=False)
    #: CPU seconds when the first timed iteration came (the world numbers them from 0).
    timed_from: list[float] = []
    first_timed = (0).to_bytes(4, "little", signed=True)
    with zenoh.open(zenoh_config(transport)) as session:
        action = session.declare_publisher(f"{PREFIX}/action/{index}", **qos)
        turn_key = f"{PREFIX}/turn/{0 if index == 0 else 'all'}"
        if index == 0:
            word = session.declare_publisher(f"{PREFIX}/word", **qos)

            def on_turn(sample: zenoh.Sample) -> None:
                payload = sample.payload.to_bytes()
                if payload == first_timed:
                    timed_from.append(time.process_time())
                word.put(payload)
                action.put(payload)

            session.declare_subscriber(turn_key, on_turn)
        else:
            # A follower acts once it has both its turn and the word of an iteration, in
            # whichever order they come.
            lock = threading.Lock()
            pending: set[bytes] = set()

            def on_input(sample: zenoh.Sample) -> None:
                payload = sample.payload.to_bytes()
                if payload == first_timed and not timed_from:
                    timed_from.append(time.process_time())
                with lock:
                    if payload not in pending:
                        pending.add(payload)
                        return
                    pending.discard(payload)
                action.put(payload)

            session.declare_subscriber(turn_key, on_input)
            session.declare_subscriber(f"{PREFIX}/word", on_input)
        session.declare_subscriber(f"{PREFIX}/stop", lambda sample: stop.set())
        session.liveliness().declare_token(f"{PREFIX}/alive/{index}")
        stop.wait(300)
        # CPU of the timed iterations (the stop comes right after the last one).
        spent = time.process_time() - (timed_from[0] if timed_from else 0.0)
    print(json.dumps({"cpu_seconds": spent}), flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("role", choices=["world", "robot"])
    parser.add_argument("--endpoint", required=True)
    parser.add_argument("--robots", type=int, default=3)
    parser.add_argument("--iterations", type=int, default=1000)
    parser.add_argument("--index", type=int, default=0)
    parser.add_argument(
        "--through-router", action="store_true", help="Be a client of a router at --endpoint."
    )
    parser.add_argument("--pace", type=float, default=None, help="Iterations/s at most.")
    args = parser.parse_args()
    client = TransportSettings(mode="client", connect=(args.endpoint,))
    if args.role == "world":
        figures = run_world(
            client if args.through_router else TransportSettings(listen=(args.endpoint,)),
            robots=args.robots,
            iterations=args.iterations,
            pace_hz=args.pace,
        )
        print(json.dumps(figures), flush=True)
    else:
        peer = TransportSettings(connect=(args.endpoint,))
        run_robot(client if args.through_router else peer, index=args.index)


if __name__ == "__main__":
    main()
