"""A follower robot written from docs/protocol.md alone: zenoh and the standard library, no
talkbots import. It learns with interval estimation and simulates its link's air as the
protocol says, so its run matches `talkbots run --in-process` (paper and context-words games).

    talkbots conformance -- python examples/outside_follower.py \\
        --run {run} --id {id} --connect {endpoint}
"""

import argparse
import json
import math
import os
import secrets
import threading
import time
from collections import Counter

import zenoh

MASK = (1 << 64) - 1
CHOICE, RADIO = 2, 4
FRAME_WAIT_SECS, ACK_WAIT_SECS = 5.0, 10.0
PACKETS = ("sent", "delivered", "dropped", "duplicated", "corrupted", "late")
WORDS = ("sent", "heard", "garbled", "lost")
STATS = [f"packets_{n}" for n in PACKETS] + [f"words_{n}" for n in WORDS]
MUST_DELIVER = {
    "encoding": zenoh.Encoding.APPLICATION_JSON,
    "priority": zenoh.Priority.DATA_HIGH,
    "congestion_control": zenoh.CongestionControl.BLOCK,
}


def mix(value):
    z = (value + 0x9E3779B97F4A7C15) & MASK
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
    return z ^ (z >> 31)


def uniform(seed, robot, iteration, purpose, slot):
    key = mix(mix(mix(mix(robot) ^ (iteration & MASK)) ^ purpose) ^ slot)
    return (mix(mix(seed) ^ key) >> 11) * 2.0**-53


def packets_per_word(words):
    return next(k for k in range(1, 17) if math.comb(16, k) >= words)


def decode(packets, words):
    """(word or None, outcome): k distinct values are a word (docs: Framing)."""
    k, distinct = packets_per_word(words), sorted(set(packets))
    if len(distinct) != k:
        return None, "lost" if len(distinct) < k else "garbled"
    word = sum(math.comb(value, i) for i, value in enumerate(distinct, start=1))
    return (word, "heard") if word < words else (None, "garbled")


def upper_bound(x, n, z, formula):
    if n == 0:
        return 1.0
    p, z2_over_n = x / n, (z * z) / n
    spread = (z / math.sqrt(n)) * math.sqrt(p * (1.0 - p) + z2_over_n / 4.0)
    denominator = 1.0 + (z2_over_n if formula == "wilson" else z2_over_n / 2.0)
    return (p + z2_over_n / 2.0 + spread) / denominator


class Follower:
    def __init__(self, session, run, robot_id, leader_id):
        self.session, self.run, self.id, self.leader_id = session, run, robot_id, leader_id
        self.who = {"robot": robot_id, "instance": secrets.token_hex(6)}
        self.lock, self.acked = threading.RLock(), threading.Event()
        self.publishers, self.declared = {}, []
        self.settings, self.index, self.leader, self.roster = None, None, None, {}
        self.present, self.ready_sent, self.in_burst = Counter(), False, False
        self.turns, self.frames, self.learned_through, self.awaiting = {}, {}, 0, None
        self.stop_after, self.finals = None, []
        self.counters, self.stats = Counter(decisions=0, updates=0), Counter()

    def send(self, tail, kind, **fields):
        key = f"talkbots/{self.run}/robot/{self.id}/{tail}"
        if key not in self.publishers:
            self.publishers[key] = self.session.declare_publisher(key, **MUST_DELIVER)
        message = {"schema_version": 3, "run": self.run, "kind": kind, **fields}
        self.publishers[key].put(json.dumps(message))

    def listen(self, tail):
        key = f"talkbots/{self.run}/{tail}"
        self.declared.append(self.session.declare_subscriber(key, self.on_sample))

    def connect(self):
        # Every input before the token: a subscription declared later may not have reached the
        # leader when it says its first word.
        for tail in ("world/control", "world/reinforcement", "world/turn", f"robot/{self.id}/turn"):
            self.listen(tail)
        self.listen(f"robot/{self.leader_id}/radio/tx")
        alive, prefix = self.session.liveliness(), f"talkbots/{self.run}/alive"
        # Kept: zenoh undeclares what is dropped.
        self.declared.append(alive.declare_subscriber(f"{prefix}/*/*", self.on_token, history=True))
        token = f"{prefix}/{self.id}/{self.who['instance']}"
        self.declared.append(alive.declare_token(token))

    def on_token(self, sample):
        with self.lock:
            robot_id = str(sample.key_expr).split("/")[-2]
            self.present[robot_id] += 1 if sample.kind == zenoh.SampleKind.PUT else -1
            self.say_ready()

    def on_sample(self, sample):
        try:
            message = json.loads(sample.payload.to_bytes())
        except ValueError:
            return  # not JSON: dropped
        handler = getattr(self, f"on_{message.get('kind')}", None)
        if handler is not None and message.get("run") == self.run:
            with self.lock:
                handler(message)

    def on_control(self, message):
        roster = message.get("roster") or self.roster
        if roster.get(self.id, self.who["instance"]) != self.who["instance"]:
            self.roster = roster  # the world plays another instance of this id: wait
        elif message["command"] == "start" and self.settings is None:
            self.start(message["settings"], roster)
        elif message["command"] == "stop":
            self.stop_after = message["last_iteration"] or 0
            if self.learned_through >= self.stop_after:
                self.finish()
            if self.id in message["acknowledged"]:
                self.acked.set()

    def start(self, game, roster):
        self.settings, self.roster = game, roster
        ids = game["roster"] or ["leader", *(f"f{i}" for i in range(1, game["robots"]))]
        self.index, self.leader = ids.index(self.id), ids[0]
        if self.leader != self.leader_id:  # told wrong: listen now, and maybe miss a word
            self.listen(f"robot/{self.leader}/radio/tx")
        self.contexts = 2 if game["scenario"] == "context-words" and game["context"] else 1
        rows, actions = self.contexts * (game["words"] + 1), game["actions"]
        self.successes = [[0.0] * actions for _ in range(rows)]
        self.tries = [[0.0] * actions for _ in range(rows)]
        self.say_ready()

    def say_ready(self):
        everyone = [*self.roster, "world"]
        if self.settings and not self.ready_sent and all(self.present[r] for r in everyone):
            self.ready_sent = True
            self.status("ready")

    def status(self, state):
        fields = {"role": "follower", "pid": os.getpid(), "state": state}
        self.send("status", "status", **self.who, **fields, counters=self.counters)

    def on_turn(self, message):
        if message.get("robot") not in (None, self.id) or self.settings is None:
            return
        t, before = message["iteration"], message.get("reinforcement_before")
        if before is not None and t - 1 > self.learned_through:
            self.learn(t - 1, before)
        if t > self.learned_through:
            self.turns.setdefault(t, (time.monotonic(), message.get("sensors")))
            self.decide()

    def on_reinforcement(self, message):
        if self.settings is not None and message["iteration"] > self.learned_through:
            self.learn(message["iteration"], message["reinforcement"])
            self.decide()

    def on_radio(self, message):
        leader = self.roster.get(self.leader)
        if message.get("instance") == leader and message["iteration"] > self.learned_through:
            self.frames.setdefault(message["iteration"], message["packets"])
            self.decide()

    def learn(self, t, reinforcement):
        if self.awaiting and self.awaiting[0] == t:
            _, row, action = self.awaiting
            self.tries[row][action] += 1.0
            self.successes[row][action] += reinforcement
            self.counters["updates"] += 1
        self.awaiting, self.learned_through = None, t
        if self.stop_after is not None and t >= self.stop_after:
            self.finish()

    def air(self, packets, t):
        """The link leader -> this follower, as docs/protocol.md#the-air-and-its-faults says."""
        radio = self.settings["radio"]
        faults = radio["links"].get(f"{self.leader}->{self.id}", radio["default"])

        def draw(slot):
            return uniform(self.settings["seed"], 0x10000 + self.index, t, RADIO, slot)

        arrived = []
        for position, value in enumerate(packets):
            b = 8 * position
            if draw(b) < (faults["burst_leave"] if self.in_burst else faults["burst_enter"]):
                self.in_burst = not self.in_burst
            burst_lost = self.in_burst and draw(b + 1) < faults["burst_drop"]
            if burst_lost or draw(b + 2) < faults["drop"]:
                self.stats["packets_dropped"] += 1
                continue
            if draw(b + 3) < faults["late"]:
                self.stats.update(packets_dropped=1, packets_late=1)
                continue
            if draw(b + 4) < faults["corrupt"]:
                value ^= 1 << min(int(draw(b + 5) * 4), 3)
                self.stats["packets_corrupted"] += 1
            arrived.append(value)
            if draw(b + 6) < faults["duplicate"]:
                arrived.append(value)
                self.stats["packets_duplicated"] += 1
        tail = 8 * len(packets)
        if len(arrived) > 1 and draw(tail) < faults["reorder"]:
            keys = [draw(tail + 1 + i) for i in range(len(arrived))]
            arrived = [v for _, v in sorted(zip(keys, arrived, strict=True))]
        return arrived

    def decide(self):
        t, game = self.learned_through + 1, self.settings
        if self.awaiting or t not in self.turns or t not in self.frames:
            return
        (_, sensors), packets, words = self.turns.pop(t), self.frames.pop(t), game["words"]
        k = packets_per_word(words)
        if packets is None:  # the frame never came: its packets sent and dropped, the word lost
            self.stats["packets_dropped"] += k
            word, outcome = None, "lost"
        else:
            word, outcome = decode(self.air(packets, t), words)
        self.stats.update(packets_sent=k, words_sent=1, **{f"words_{outcome}": 1})
        light = (sensors or {}).get("light_level", 0.0)
        context = int(light >= 0.5) if self.contexts > 1 else 0
        row, learner = context * (words + 1) + (words if word is None else word), game["learner"]
        counts = zip(self.successes[row], self.tries[row], strict=True)
        bounds = [upper_bound(x, n, learner["z"], learner["formula"]) for x, n in counts]
        tied = [i for i, b in enumerate(bounds) if b >= max(bounds) - 1e-9]
        u = uniform(game["seed"], self.index, t, CHOICE, 0)
        action = tied[min(math.floor(u * len(tied)), len(tied) - 1)]
        self.awaiting = (t, row, action)
        self.counters["decisions"] += 1
        self.send("action", "action", iteration=t, **self.who, action=action, heard=word)

    def expire(self):
        with self.lock:
            leader_away = not self.present[self.leader]
            for t, (came, _) in list(self.turns.items()):
                late = leader_away or time.monotonic() - came > FRAME_WAIT_SECS
                if t not in self.frames and late:
                    self.counters["transmissions_missing"] += 1
                    self.frames[t] = None
            self.decide()

    def finish(self):
        if self.finals or self.settings is None:
            return
        stats = {name: self.stats[name] for name in STATS}
        stats["packets_delivered"] = stats["packets_sent"] - stats["packets_dropped"]
        common = {"iteration": self.learned_through, "robot": self.id, "final": True}
        table = {"role": "follower", "successes": self.successes, "tries": self.tries}
        self.finals = [
            ("table", "table", {**common, **table, "word_map": None, "parts": []}),
            ("radio/stats", "radio_stats", {**common, "sender": self.leader, **stats}),
        ]
        self.say_finals()

    def say_finals(self):
        for tail, kind, fields in self.finals:
            self.send(tail, kind, **fields)
        self.status("stopping")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", required=True)
    parser.add_argument("--id", required=True, help="its id in the game: f1, f2, ...")
    parser.add_argument("--connect", required=True, help="the world's endpoint")
    parser.add_argument(
        "--leader-id", default="leader", help="the game's leader (its roster's first)"
    )
    parser.add_argument("--mode", default="peer", choices=("peer", "client"))
    args = parser.parse_args()
    config = zenoh.Config()
    config.insert_json5("mode", json.dumps(args.mode))
    config.insert_json5("connect/endpoints", json.dumps([args.connect]))
    config.insert_json5("scouting/multicast/enabled", "false")
    robot = Follower(zenoh.open(config), args.run, args.id, args.leader_id)
    robot.connect()
    while not robot.finals:
        time.sleep(0.2)  # the loop that acts on silence when a frame never comes
        robot.expire()
    deadline = time.monotonic() + ACK_WAIT_SECS
    while not robot.acked.wait(1.0) and time.monotonic() < deadline:
        with robot.lock:
            robot.say_finals()
    os._exit(0)  # zenoh's close can hang for seconds (docs: field notes); nothing is left to say


if __name__ == "__main__":
    main()
