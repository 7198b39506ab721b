"""Cost of the channel per link-step at 10, 1,000 and 100,000 directed links (one core).

Run: ``python -m auv_formation_env.app.benchmarks.channel [--json]``. Each step records every
vehicle's 6-value payload, draws a delay and a loss for every link, schedules the messages and
delivers what is due (uniform delay in [0, 1] s, 10 % Bernoulli loss, dt = 0.1 s, one world).
The links are distinct random pairs among isqrt(2 links) + 2 vehicles. Best of five repeats.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from auv_formation_env.comms import (
    BernoulliLoss,
    Channel,
    ChannelConfig,
    LinkSet,
    UniformDelay,
    ring_ticks,
)
from auv_formation_env.util.runtime import keep_freed_memory


def random_links(n_links: int, rng: np.random.Generator) -> LinkSet:
    n = math.isqrt(2 * n_links) + 2  # n (n - 1) >= 2 links: room to skip self-pairs
    pairs = rng.permutation(n * n)
    pairs = pairs[pairs // n != pairs % n][:n_links]
    return LinkSet(pairs // n, pairs % n, np.ones(n_links), n_nodes=n)


def measure(n_links: int, batch: int = 1, repeats: int = 5, min_time: float = 0.3) -> dict:
    rng = np.random.default_rng(0)
    links = random_links(n_links, rng)
    delay, loss = UniformDelay(0.0, 1.0), BernoulliLoss(0.1)
    config = ChannelConfig(dt=0.1)
    channel = Channel(config, batch, links.n_nodes, 6, ring_ticks(delay.max_delay, 0.1, 10**9),
                      10**9)
    channel.grow(n_links)
    for world in range(batch):
        channel.configure(world, delay.form(), loss.form(), np.uint64(1 + world),
                          np.uint64(2 + world))
    channel.restart(np.ones(batch, dtype=bool))
    receivers = np.broadcast_to(links.receivers, (batch, n_links)).copy()
    senders = np.broadcast_to(links.senders, (batch, n_links)).copy()
    weights = np.ones((batch, n_links))
    payload = rng.normal(size=(batch, links.n_nodes, 6))
    steps = 1
    while True:
        start = time.perf_counter()
        for _ in range(steps):
            channel.step(payload, receivers, senders, weights)
        if time.perf_counter() - start > min_time / 4 or steps > 1 << 18:
            break
        steps *= 4
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(steps):
            channel.step(payload, receivers, senders, weights)
        best = min(best, (time.perf_counter() - start) / steps)
    return {
        "links": n_links,
        "vehicles": links.n_nodes,
        "seconds_per_step": best,
        "nanoseconds_per_link_step": best / (n_links * batch) * 1e9,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--links", type=int, nargs="+", default=[10, 1000, 100_000])
    args = parser.parse_args(argv)
    keep_freed_memory()
    rows = [measure(n) for n in args.links]
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print(f"{'links':>8} {'vehicles':>8} {'us/step':>10} {'ns/link-step':>13}")
    for r in rows:
        print(f"{r['links']:>8} {r['vehicles']:>8} {r['seconds_per_step'] * 1e6:>10.1f} "
              f"{r['nanoseconds_per_link_step']:>13.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
