#!/usr/bin/env python3
"""Benchmark (not a test: pytest does not collect it): round-trip latency
rclpy publish -> bfp_force_node -> rclpy receipt of the ForceEstimate, at
1 kHz and at 10 kHz input, next to the same echo done by a pure rclpy node
(JointState in, ForceEstimate out, header copied) in the same run; CPU use
of both echoing processes; messages lost.

Three processes per run, as in a lab: the fake instrument (publisher, wall
clock stamps taken just before publish), the echoing node, and this
process receiving. Latency = receipt time - stamp (one clock, CLOCK_REALTIME).
CPU = (utime + stime) of the echoing process over the streaming window, from
/proc/<pid>/stat, in % of one core.

Runs inside scripts/netns-run.sh (re-executes itself there when needed):

  .venv/bin/python tests/rclpy/bench_latency.py [--seconds-1k 5] [--seconds-10k 3] [--json]
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
DOMAIN = 179


def in_netns() -> bool:
    ns = os.environ.get("BFP_NETNS")
    try:
        return bool(ns) and ns == os.readlink("/proc/self/ns/net")
    except OSError:
        return False


def echo_node(namespace: str) -> int:
    """The pure rclpy echo: what a Python node doing the same job costs."""
    import signal

    import rclpy
    from bfp_interfaces.msg import ForceEstimate
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions
    from sensor_msgs.msg import JointState

    import node_harness as nh

    stop = {"now": False}
    signal.signal(signal.SIGINT, lambda *_: stop.update(now=True))
    signal.signal(signal.SIGTERM, lambda *_: stop.update(now=True))
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("rclpy_echo", namespace=namespace)
    pub = node.create_publisher(ForceEstimate, "force/estimate", nh.reliable_qos())
    k = 6.38e-4

    def on_piezo(m):
        out = ForceEstimate()
        out.header = m.header
        x = m.position[0] if len(m.position) else float("nan")
        out.deflection = x
        out.force = k * x
        out.stiffness = k
        out.pressure = 245.16625
        out.tier = "linear"
        out.valid = True
        pub.publish(out)

    node.create_subscription(JointState, "piezo/position", on_piezo, nh.reliable_qos())
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    print("rclpy_echo: ready", file=sys.stderr, flush=True)
    while not stop["now"]:
        ex.spin_once(timeout_sec=0.1)
    node.destroy_node()
    rclpy.shutdown()
    return 0


def cpu_seconds(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    # fields[0] is state (field 3); utime, stime are fields 14, 15.
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def percentile(xs, q):
    if not xs:
        return float("nan")
    xs = sorted(xs)
    i = min(len(xs) - 1, max(0, int(round(q / 100 * (len(xs) - 1)))))
    return xs[i]


def node_values(diag, fqn):
    """The latest /diagnostics key-values of the node (hardware_id = its name)."""
    for arr in reversed(diag.snapshot()):
        for st in arr.status:
            if st.hardware_id == fqn:
                return {kv.key: kv.value for kv in st.values}
    return {}


def node_samples(diag, fqn):
    """The node's own count of piezo samples (its /diagnostics 'samples')."""
    v = node_values(diag, fqn).get("samples")
    return int(float(v)) if v is not None else None


def run_one(peer, target, namespace, pid, rate, seconds, domain, diag=None):
    """Stream `rate` Hz for `seconds` into namespace; latencies of the
    estimates that come back."""
    from bfp_interfaces.msg import ForceEstimate

    import node_harness as nh

    est = peer.collect(ForceEstimate, f"{namespace}/force/estimate", keep=nh.cdr_header_stamp_ns, raw=True)
    peer.wait_matched(30, subscriptions=[est])  # else the first seconds may go to nobody
    nh.probe(peer, namespace, est)  # ... and the echo's writer sees our reader
    fqn = f"{namespace}/bfp_force_node"
    before = None
    if diag is not None and target == "bfp_force_node":
        k = len(diag)  # a status published after the probes: the count before the stream
        diag.wait_for(lambda xs: len(xs) > k + 1, 5, "fresh diagnostics")
        before = node_samples(diag, fqn)
    n = int(rate * seconds)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    inst = subprocess.Popen(
        [sys.executable, str(HERE / "fake_instrument.py"), "--namespace", namespace, "--domain", str(domain),
         "--wave", "triangle", "--amplitude", "1e-6", "--period", "1", "--rate", str(rate), "--count", str(n),
         "--stamp", "wall", "--pressure-steps", "245.16625" if target == "bfp_force_node" else "",
         "--pressure-rate", "10",
         "--wait-subscribers", "1", "--linger", "2", "--quiet"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, start_new_session=True)
    try:
        # The streaming window: from the first estimate to the last.
        est.wait_for(lambda xs: len(xs) >= 1 or inst.poll() is not None, 40, "the first estimate")
        if not len(est):
            raise RuntimeError(f"{target}: no estimate; fake instrument: {inst.communicate(timeout=5)[1]}")
        # CPU over the window in which estimates flow: sampled every 50 ms,
        # up to the last sample at which the count still grew.
        samples = [(time.monotonic(), cpu_seconds(pid), cpu_seconds(inst.pid), cpu_seconds(os.getpid()), len(est))]
        deadline = time.monotonic() + seconds * 3 + 10
        while time.monotonic() < deadline and inst.poll() is None and len(est) < n:
            time.sleep(0.05)
            try:
                samples.append((time.monotonic(), cpu_seconds(pid), cpu_seconds(inst.pid),
                                cpu_seconds(os.getpid()), len(est)))
            except (FileNotFoundError, ProcessLookupError):  # the publisher just exited
                break
        last = max(i for i, x in enumerate(samples) if x[4] > samples[max(0, i - 1)][4] or i == 0)
        (t0, c0, i0, r0, _), (t1, c1, i1, r1, _) = samples[0], samples[last]
        out, err = inst.communicate(timeout=30)
    finally:
        if inst.poll() is None:
            inst.kill()
            inst.wait(5)
    if inst.returncode != 0:
        raise RuntimeError(f"fake instrument failed: {err}")
    summary = json.loads(out.strip().splitlines()[-1])
    time.sleep(1.5)  # stragglers of a reliable stream; and one more 1 Hz diagnostics
    with est._cv:
        pairs = [(s, r) for s, r in zip(est.items, est.times) if not nh.is_probe(s)]
    stamps = [s for s, _ in pairs]
    recv = [r for _, r in pairs]
    peer.destroy(est)
    after = node_samples(diag, fqn) if before is not None else None
    lat = [(r - s) / 1e6 for s, r in zip(stamps, recv)]
    # Warm-up: the first 200 ms (DDS repair of samples sent while the reader
    # was still matching arrives at the next 100 ms heartbeat).
    skip = int(rate * 0.2) if len(lat) > 4 * rate * 0.2 else 0
    lat = lat[skip:]
    sent = summary["piezo_total"]
    return {
        "target": target, "rate_hz": rate, "sent": sent, "received": len(set(stamps)),
        "lost": sent - len(set(stamps)),
        # Of those lost, how many never reached the node (its own sample count):
        "lost_before_node": (sent - (after - before)) if before is not None and after is not None else None,
        # What the node says of itself (its /diagnostics values after the run).
        "node_diagnostics": {k: v for k, v in node_values(diag, fqn).items()
                             if k in ("samples", "queue_depth_max", "publish_failed")}
        if before is not None else None,
        "p50_ms": statistics.median(lat) if lat else float("nan"),
        "p99_ms": percentile(lat, 99), "max_ms": max(lat) if lat else float("nan"),
        "cpu_percent": 100.0 * (c1 - c0) / (t1 - t0) if t1 > t0 else float("nan"),
        "publisher_cpu_percent": 100.0 * (i1 - i0) / (t1 - t0) if t1 > t0 else float("nan"),
        "receiver_cpu_percent": 100.0 * (r1 - r0) / (t1 - t0) if t1 > t0 else float("nan"),
        "achieved_hz": sent / max(1e-9, summary.get("stream_seconds") or seconds),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds-1k", type=float, default=5.0, help="seconds of 1 kHz input per target")
    ap.add_argument("--seconds-10k", type=float, default=3.0, help="seconds of 10 kHz input per target")
    ap.add_argument("--params", default=None, help="params file of the node (default: launch_config/bfp_pull.yaml)")
    ap.add_argument("--json", action="store_true", help="print the rows as JSON")
    ap.add_argument("--targets", default="node,echo", help="which echoes to measure: node, echo or both")
    ap.add_argument("--domain", type=int, default=DOMAIN)
    ap.add_argument("--echo-node", metavar="NS", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.echo_node:
        return echo_node(args.echo_node)
    root = HERE.parents[1]
    if not in_netns():
        os.execv(str(root / "scripts/netns-run.sh"),
                 [str(root / "scripts/netns-run.sh"), "--domain", str(args.domain), "--", sys.executable,
                  str(Path(__file__).resolve()), *(argv if argv is not None else sys.argv[1:])])

    import node_harness as nh

    if "node" in args.targets:
        nh.build_binaries()
    params = Path(args.params) if args.params else nh.SCENES / "bfp_pull.yaml"
    peer = nh.Peer(args.domain, name="bench_receiver")
    procs = []
    rows = []
    try:
        targets = []
        wanted = set(args.targets.split(","))
        if "node" in wanted:
            node = nh.NodeProcess(["--params-file", str(params), "--ros-args", "-r", "__ns:=/bench_node"],
                                  args.domain)
            procs.append(node)
            targets.append(("bfp_force_node", "/bench_node", node))
        if "echo" in wanted:
            echo = nh.NodeProcess([str(Path(__file__).resolve()), "--echo-node", "/bench_echo"], args.domain,
                                  binary=Path(sys.executable), ready_line="rclpy_echo: ready")
            procs.append(echo)
            targets.append(("rclpy echo", "/bench_echo", echo))
        for p in procs:
            p.wait_ready(30)
        from diagnostic_msgs.msg import DiagnosticArray

        diag = peer.collect(DiagnosticArray, "/diagnostics", qos=nh.reliable_qos(100))
        for rate, seconds in ((1000, args.seconds_1k), (10000, args.seconds_10k)):
            for target, ns, proc in targets:
                rows.append(run_one(peer, target, ns, proc.pid, rate, seconds, args.domain, diag))
                print(f"  done: {target} at {rate} Hz", file=sys.stderr, flush=True)
    finally:
        for p in procs:
            p.stop(timeout=10) if p.alive() else None
            p.kill()
        peer.close()
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        print(f"{'target':<16}{'input':>9}{'sent':>8}{'recv':>8}{'lost':>6}{'p50 ms':>9}{'p99 ms':>9}"
              f"{'max ms':>9}{'CPU %':>8}{'sent Hz':>9}{'pub CPU':>9}{'recv CPU':>9}{'lost in':>9}")
        for r in rows:
            print(f"{r['target']:<16}{r['rate_hz'] / 1000:>7.0f}k{r['sent']:>8}{r['received']:>8}{r['lost']:>6}"
                  f"{r['p50_ms']:>9.3f}{r['p99_ms']:>9.3f}{r['max_ms']:>9.2f}{r['cpu_percent']:>8.1f}"
                  f"{r['achieved_hz']:>9.0f}{r['publisher_cpu_percent']:>9.1f}{r['receiver_cpu_percent']:>9.1f}"
                  f"{'' if r['lost_before_node'] is None else r['lost_before_node']:>9}")
        for r in rows:
            if r["node_diagnostics"]:
                print(f"  {r['target']} at {r['rate_hz'] / 1000:.0f}k, its own diagnostics: "
                      + ", ".join(f"{k} {v}" for k, v in r["node_diagnostics"].items()))
        print("latency: rclpy publish (stamp) -> echoing node -> rclpy receipt of ForceEstimate; "
              "CPU: % of one core while streaming, of the echoing process (and of the publisher, the receiver); "
              "lost in: samples that never reached bfp_force_node (its diagnostics 'samples' count)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
