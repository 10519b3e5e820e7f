#!/usr/bin/env python3
"""The speed of `bfp_force` from Python (docs/python.md quotes its figures):
`Scene.forces` on 10^6 deflections of the paper's example cell through
each tier (the table built once before, as the first call builds it),
and the table tier on two threads at once against the same work on one
thread. A benchmark, not a test: it prints JSON lines and asserts
nothing.

Usage: python python/bench.py [--samples N] [--repeats R]
"""
import argparse
import json
import os
import platform
import threading
import time

import numpy as np

import bfp_force


def best(f, repeats):
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return min(times), float(np.median(times))


def cpu_name():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", type=int, default=1_000_000)
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()
    scene = bfp_force.Scene()
    # Pushing to 0.4 um, pulling to 2 um: inside the table on both sides.
    xs = np.linspace(-4e-7, 2.0e-6, a.samples)
    machine = {"cpu": cpu_name(), "cores": os.cpu_count(), "python": platform.python_version(),
               "numpy": np.__version__}
    print(json.dumps({"machine": machine}))
    t = time.perf_counter()
    scene.forces(xs[:1], tier="table")
    print(json.dumps({"what": "first call (the table built)", "seconds": round(time.perf_counter() - t, 4)}))
    for tier in ("linear", "table", "auto"):
        lo, med = best(lambda: scene.forces(xs, tier=tier), a.repeats)
        print(json.dumps({"what": f"forces, {a.samples} deflections", "tier": tier, "best_s": round(lo, 4),
                          "median_s": round(med, 4), "ns_per_sample": round(1e9 * lo / a.samples, 1)}))
    n_exact = max(1, a.samples // 100)
    lo, med = best(lambda: scene.forces(xs[:: a.samples // n_exact], tier="exact"), a.repeats)
    print(json.dumps({"what": f"forces, {n_exact} deflections", "tier": "exact", "best_s": round(lo, 4),
                      "median_s": round(med, 4), "ns_per_sample": round(1e9 * lo / n_exact, 1)}))

    # Two calls of the table tier: one after the other on one thread, and
    # at once on two threads (the GIL released inside forces).
    def one_thread():
        scene.forces(xs, tier="table")
        scene.forces(xs, tier="table")

    def two_threads():
        ts = [threading.Thread(target=scene.forces, args=(xs,), kwargs={"tier": "table"}) for _ in range(2)]
        for t in ts:
            t.start()
        for t in ts:
            t.join()

    one, one_med = best(one_thread, a.repeats)
    two, two_med = best(two_threads, a.repeats)
    print(json.dumps({"what": f"2 x forces, {a.samples} deflections each, table tier", "one_thread_s": round(one, 4),
                      "two_threads_s": round(two, 4), "speedup": round(one / two, 2),
                      "median_one_thread_s": round(one_med, 4), "median_two_threads_s": round(two_med, 4)}))


if __name__ == "__main__":
    main()
