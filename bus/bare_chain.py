"""A bare zenoh chain with the hops of one talkbots iteration, for `talkbots bench`.

world -> leader (cue) -> followers (word) -> world (actions): the same hops and message count
as an iteration, with raw bytes, no validation, no learning, no physics. It is the floor our
distributed iteration is measured against.
"""

from __future__ import annotations

import argparse
import json
import statistics
import threading
import time

import zenoh

from bus.transport import zenoh_config
from schemas.transport import TransportSettings

PREFIX = "talkbots-bench"
WARM_UP_ITERATIONS = 20


def run_world(transport: TransportSettings, *, robots: int, iterations: int) -> dict[str, float]:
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
        ready = threading.Event()
        present: set[str] = set()

        def on_alive(sample: zenoh.Sample) -> None:
            present.add(str(sample.key_expr))
            if len(present) >= robots:
                ready.set()

        session.liveliness().declare_subscriber(f"{PREFIX}/alive/*", on_alive, history=True)
        if not ready.wait(60):
            raise SystemExit("bench chain: robots did not come")
        cue = session.declare_publisher(f"{PREFIX}/cue", express=True)

        def one_iteration(iteration: int, timeout_secs: float) -> bool:
            with lock:
                count[0] = 0
                arrived.clear()
            cue.put(iteration.to_bytes(4, "little", signed=True))
            return arrived.wait(timeout_secs)

        # Warm-up, untimed: peers that joined last may not have met each other yet (the
        # leader's words reach a follower only once they are directly connected).
        deadline = time.monotonic() + 60
        while not all(one_iteration(-1, 1.0) for _ in range(WARM_UP_ITERATIONS)):
            if time.monotonic() > deadline:
                raise SystemExit("bench chain: the troupe never completed an iteration")
        latencies = []
        started = time.perf_counter()
        for iteration in range(iterations):
            begun = time.perf_counter()
            if not one_iteration(iteration, 10.0):
                raise SystemExit(f"bench chain: iteration {iteration} timed out")
            latencies.append(time.perf_counter() - begun)
        wall = time.perf_counter() - started
        session.put(f"{PREFIX}/stop", b"")
    latencies.sort()
    return {
        "iterations_per_second": iterations / wall,
        "latency_p50_ms": 1000 * statistics.median(latencies),
        "latency_p99_ms": 1000 * latencies[int(0.99 * (len(latencies) - 1))],
    }


def run_robot(transport: TransportSettings, *, index: int) -> None:
    stop = threading.Event()
    with zenoh.open(zenoh_config(transport)) as session:
        action = session.declare_publisher(f"{PREFIX}/action/{index}", express=True)
        if index == 0:
            word = session.declare_publisher(f"{PREFIX}/word", express=True)

            def on_cue(sample: zenoh.Sample) -> None:
                payload = sample.payload.to_bytes()
                word.put(payload)
                action.put(payload)

            session.declare_subscriber(f"{PREFIX}/cue", on_cue)
        else:
            session.declare_subscriber(
                f"{PREFIX}/word", lambda sample: action.put(sample.payload.to_bytes())
            )
        session.declare_subscriber(f"{PREFIX}/stop", lambda sample: stop.set())
        session.liveliness().declare_token(f"{PREFIX}/alive/{index}")
        stop.wait(300)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("role", choices=["world", "robot"])
    parser.add_argument("--endpoint", required=True)
    parser.add_argument("--robots", type=int, default=3)
    parser.add_argument("--iterations", type=int, default=1000)
    parser.add_argument("--index", type=int, default=0)
    args = parser.parse_args()
    if args.role == "world":
        figures = run_world(
            TransportSettings(listen=(args.endpoint,)),
            robots=args.robots,
            iterations=args.iterations,
        )
        print(json.dumps(figures), flush=True)
    else:
        run_robot(TransportSettings(connect=(args.endpoint,)), index=args.index)


if __name__ == "__main__":
    main()
