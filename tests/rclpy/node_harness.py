"""Harness for the bfp_force_node tests and benchmark: building and starting
the node, an rclpy peer (its own context and domain, spun on a thread),
collectors that wait on conditions with deadlines, and the `bfp solve`
reference (from the `bfp_force` Python package). conftest.py wraps these in fixtures; bench_latency.py uses them
directly. Nothing here sleeps for luck: every wait has a condition and a
deadline, and a missed deadline raises with what was seen so far.
"""
from __future__ import annotations

import json
import math
import os
import signal as _signal
import subprocess
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Callable, Dict, List, Optional, Sequence

ROOT = Path(__file__).resolve().parents[2]
RELEASE = ROOT / "target" / "release"
NODE_BIN = RELEASE / "bfp_force_node"
BFP_BIN = RELEASE / "bfp"
SCENES = ROOT / "launch_config"
READY_LINE = "bfp_force_node: ready"
PRESSURE = 245.16625  # 2.5 cmH2O, the scenes' dp


class HarnessError(AssertionError):
    """A deadline passed or a process misbehaved (an assertion failure for pytest)."""


def build_binaries(timeout: float = 1800.0) -> Dict[str, Path]:
    """cargo build --release of both binaries (once per session: cargo is
    incremental, a no-op build takes a fraction of a second). With
    BFP_BIN_DIR set, the binaries there are used as they are (no build)."""
    global NODE_BIN, BFP_BIN
    given = os.environ.get("BFP_BIN_DIR")
    if given:
        NODE_BIN, BFP_BIN = Path(given) / "bfp_force_node", Path(given) / "bfp"
        for b in (NODE_BIN, BFP_BIN):
            if not os.access(b, os.X_OK):
                raise HarnessError(f"BFP_BIN_DIR={given}: no executable {b.name} there")
        return {"node": NODE_BIN, "bfp": BFP_BIN}
    r = subprocess.run(
        ["cargo", "build", "--release", "--quiet", "--bin", "bfp_force_node", "--bin", "bfp"],
        cwd=ROOT, capture_output=True, text=True, timeout=timeout,
    )
    if r.returncode != 0:
        raise HarnessError("cargo build --release --bin bfp_force_node --bin bfp failed:\n" + r.stderr[-4000:])
    return {"node": NODE_BIN, "bfp": BFP_BIN}


# ------------------------------------------------------------------ params files
def yaml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)  # a JSON string is a YAML string
    if isinstance(v, float):
        return repr(v)
    return str(v)


def scene_params(scene: str) -> Dict[str, object]:
    """The ros__parameters of launch_config/<scene>.yaml as a dict (values as
    YAML would type them)."""
    import yaml

    doc = yaml.safe_load((SCENES / f"{scene}.yaml").read_text())
    (entry,) = doc.values()
    return dict(entry["ros__parameters"])


def write_params(path: Path, scene: str = "bfp_pull", node_key: str = "/**", **overrides) -> Path:
    """A params file: the scene's parameters with overrides, under node_key."""
    params = scene_params(scene)
    params.update(overrides)
    lines = [f"{node_key}:", "  ros__parameters:"]
    lines += [f"    {k}: {yaml_value(v)}" for k, v in params.items()]
    path.write_text("\n".join(lines) + "\n")
    return path


# ------------------------------------------------------------------ the node process
class NodeProcess:
    """bfp_force_node as a child process.

    Started the way `env --default-signal=INT node ...` would be: SIGINT at
    its default disposition (Popen's child inherits ours otherwise, and
    pytest's may be anything), in a session of its own so a leftover can be
    killed with its group. stderr is read on a thread; `ready` is set when
    the node prints its ready line. In `env`, a value None removes the
    variable. `prefix` goes before the command (a wrapper that execs it, so
    the pid stays the node's: `unshare --net -- ...`, say).
    """

    def __init__(self, args: Sequence[str], domain: int, env: Optional[dict] = None,
                 binary: Optional[Path] = None, log_path: Optional[Path] = None, ready_line: str = READY_LINE,
                 prefix: Sequence[str] = ()):
        self.args = [str(binary or NODE_BIN), *map(str, args)]
        self.ready_line = ready_line
        e = dict(os.environ)
        e.update({
            "ROS_DOMAIN_ID": str(domain),
            "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
            "ROS_DISTRO": e.get("ROS_DISTRO", "kilted"),
            "RUST_BACKTRACE": "1",
        })
        for k, v in (env or {}).items():
            if v is None:
                e.pop(k, None)
            else:
                e[k] = v
        self.log_path = log_path
        self.lines: List[str] = []
        self.ready = threading.Event()
        self._lock = threading.Lock()
        self.proc = subprocess.Popen(
            [*prefix, "env", "--default-signal=INT", *self.args],
            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
            env=e, start_new_session=True, text=True, errors="replace",
        )
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        log = open(self.log_path, "a") if self.log_path else None
        try:
            for line in self.proc.stdout:
                with self._lock:
                    self.lines.append(line.rstrip("\n"))
                if log:
                    log.write(line)
                    log.flush()
                if self.ready_line in line:
                    self.ready.set()
        finally:
            if log:
                log.close()

    @property
    def pid(self) -> int:
        return self.proc.pid

    def output(self, tail: int = 60) -> str:
        with self._lock:
            return "\n".join(self.lines[-tail:])

    def wait_ready(self, timeout: float = 20.0) -> "NodeProcess":
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.ready.wait(0.05):
                return self
            if self.proc.poll() is not None:
                self._reader.join(2)
                raise HarnessError(f"{self.args[0]} exited with {self.proc.returncode} before "
                                   f"'{self.ready_line}':\n{self.output()}")
        raise HarnessError(f"{self.args[0]} not ready within {timeout} s:\n{self.output()}")

    def alive(self) -> bool:
        return self.proc.poll() is None

    def send(self, sig: int):
        if self.alive():
            self.proc.send_signal(sig)

    def wait(self, timeout: float = 15.0) -> int:
        try:
            rc = self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.kill()
            raise HarnessError(f"bfp_force_node did not exit within {timeout} s:\n{self.output()}")
        self._reader.join(2)
        return rc

    def stop(self, sig: int = _signal.SIGINT, timeout: float = 15.0) -> int:
        """Send sig and wait for the exit code."""
        self.send(sig)
        return self.wait(timeout)

    def kill(self):
        """SIGKILL the process group (the node and anything it started)."""
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, _signal.SIGKILL)
            except ProcessLookupError:
                pass
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                pass
        self._reader.join(2)


# ------------------------------------------------------------------ rclpy peer
def reliable_qos(depth: int = 1000, transient_local: bool = False):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        depth=depth, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if transient_local else DurabilityPolicy.VOLATILE,
    )


class Collector:
    """Messages of one subscription, with a condition to wait on."""

    def __init__(self, name: str, keep: Optional[Callable] = None):
        self.name = name
        self.keep = keep or (lambda m: m)
        self.items: list = []
        self.times: List[int] = []  # receipt times, time.time_ns()
        self._cv = threading.Condition()
        self.sub = None

    def __call__(self, msg):
        t = time.time_ns()
        item = self.keep(msg)
        with self._cv:
            self.items.append(item)
            self.times.append(t)
            self._cv.notify_all()

    def __len__(self):
        with self._cv:
            return len(self.items)

    def snapshot(self) -> list:
        with self._cv:
            return list(self.items)

    def clear(self):
        with self._cv:
            self.items.clear()
            self.times.clear()

    def wait_for(self, pred: Callable[[list], bool], timeout: float, what: str = "") -> list:
        deadline = time.monotonic() + timeout
        with self._cv:
            while not pred(self.items):
                left = deadline - time.monotonic()
                if left <= 0:
                    last = self.items[-3:]
                    raise HarnessError(f"{self.name}: timed out after {timeout} s waiting for "
                                       f"{what or 'a condition'}; {len(self.items)} received; last: {last}")
                self._cv.wait(min(left, 0.1))
            return list(self.items)

    def wait_count(self, n: int, timeout: float) -> list:
        return self.wait_for(lambda xs: len(xs) >= n, timeout, f"{n} messages")


class Peer:
    """An rclpy node in a context of its own (domain `domain`), spun by a
    SingleThreadedExecutor on a daemon thread."""

    def __init__(self, domain: int, name: str = "bfp_test_peer", namespace: str = "/"):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        self.domain = domain
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(name, namespace=namespace, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._stop = False
        self._thread = threading.Thread(target=self._spin, name=f"peer-{name}", daemon=True)
        self._thread.start()

    def _spin(self):
        # An entity destroyed while the executor waits on it makes spin_once
        # raise once (rclpy InvalidHandle and kin): keep spinning, or every
        # later test of the module would hear nothing. Errors are kept.
        self.spin_errors: List[str] = []
        while not self._stop and self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception as e:
                if self._stop or not self.context.ok():
                    return
                self.spin_errors.append(repr(e))

    def collect(self, msg_type, topic: str, qos=None, keep: Optional[Callable] = None,
                raw: bool = False) -> Collector:
        """raw: keep() gets the serialized CDR bytes (no deserialisation: the
        cheapest receiver rclpy has, for high rates)."""
        c = Collector(topic, keep)
        c.sub = self.node.create_subscription(msg_type, topic, c, qos or reliable_qos(), raw=raw)
        return c

    def publisher(self, msg_type, topic: str, qos=None):
        return self.node.create_publisher(msg_type, topic, qos or reliable_qos())

    def destroy(self, entity):
        """Destroy a subscription, publisher or client made by this peer."""
        from rclpy.client import Client
        from rclpy.publisher import Publisher

        if isinstance(entity, Collector):
            entity = entity.sub
        if isinstance(entity, Publisher):
            self.node.destroy_publisher(entity)
        elif isinstance(entity, Client):
            self.node.destroy_client(entity)
        else:
            self.node.destroy_subscription(entity)

    def call(self, srv_type, name: str, request, timeout: float = 10.0, attempt_timeout: float = 3.0):
        """Call a service, waiting (with deadlines) for it and for the answer.

        A request sent right after wait_for_service() can still be lost: the
        graph shows the server before every DDS endpoint pair of the service
        has matched (requests and responses are volatile). So an unanswered
        request is sent again after attempt_timeout, until `timeout`; the
        requests here are idempotent. `self.retries` counts the resends."""
        client = self.node.create_client(srv_type, name)
        try:
            if not client.wait_for_service(timeout_sec=timeout):
                raise HarnessError(f"service {name} not available within {timeout} s")
            deadline = time.monotonic() + timeout
            attempts = 0
            while True:
                attempts += 1
                done = threading.Event()
                future = client.call_async(request)
                future.add_done_callback(lambda _f: done.set())
                left = deadline - time.monotonic()
                if done.wait(max(0.0, min(attempt_timeout, left))):
                    self.retries = getattr(self, "retries", 0) + attempts - 1
                    return future.result()
                client.remove_pending_request(future)
                if time.monotonic() >= deadline:
                    raise HarnessError(f"service {name}: no response within {timeout} s ({attempts} requests)")
        finally:
            self.node.destroy_client(client)

    def wait_graph(self, pred: Callable[[], bool], timeout: float, what: str):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if pred():
                return
            time.sleep(0.05)
        raise HarnessError(f"graph: timed out after {timeout} s waiting for {what}")

    def wait_matched(self, timeout: float = 15.0, publishers=(), subscriptions=()):
        """Wait until every publisher has a matched subscription and every
        subscription (a Collector or rclpy Subscription) a matched publisher."""
        subs = [s.sub if isinstance(s, Collector) else s for s in subscriptions]

        def matched():
            return (all(p.get_subscription_count() >= 1 for p in publishers)
                    and all(s.get_publisher_count() >= 1 for s in subs))

        what = ", ".join([p.topic_name for p in publishers] + [s.topic_name for s in subs])
        self.wait_graph(matched, timeout, f"DDS matches on {what}")

    def close(self):
        import rclpy

        self._stop = True
        self._thread.join(5)
        try:
            self.executor.shutdown(timeout_sec=1)
            self.node.destroy_node()
        finally:
            if self.context.ok():
                rclpy.shutdown(context=self.context)


# ------------------------------------------------------------------ the reference
class Reference:
    """`bfp solve --tier exact --json` for given params file, deflection and
    pressure, from the `bfp_force` Python package (`Scene.solve`: the same
    Rust code and the same JSON as the CLI, without a process per answer),
    cached and run on a small thread pool (the package releases the GIL).
    A deflection without a solution gives what the CLI would: `error`, `_rc`
    2 and `_stderr` its line; a solution `_rc` 0."""

    def __init__(self):
        self._cache: Dict[tuple, dict] = {}
        self._scenes: Dict[str, object] = {}

    def scene(self, params: Path):
        """The `bfp_force.Scene` of a params file (read once)."""
        import bfp_force

        key = str(params)
        if key not in self._scenes:
            self._scenes[key] = bfp_force.Scene.from_params_file(key)
        return self._scenes[key]

    def _run(self, params: Path, deflection: float, pressure: Optional[float]) -> dict:
        try:
            d = self.scene(params).solve(deflection=deflection, tier="exact", pressure=pressure)
        except ValueError as e:
            return {"error": str(e), "_rc": 2, "_stderr": f"bfp: {e}"}
        d["_rc"] = 0
        d["_stderr"] = ""
        return d

    def solve_many(self, params: Path, deflections: Sequence[float], pressure: Optional[float] = None) -> List[dict]:
        keys = [(str(params), float(x), pressure) for x in deflections]
        todo = sorted({k for k in keys if k not in self._cache})
        for k in todo:
            self.scene(Path(k[0]))  # read each file once, before the threads
        with ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as pool:
            for k, d in zip(todo, pool.map(lambda k: self._run(Path(k[0]), k[1], k[2]), todo)):
                self._cache[k] = d
        return [self._cache[k] for k in keys]

    def solve(self, params: Path, deflection: float, pressure: Optional[float] = None) -> dict:
        return self.solve_many(params, [deflection], pressure)[0]

    def solve_force(self, params: Path, force: float) -> dict:
        """`bfp solve --force F --json` (the state at a given force), cached."""
        key = ("force", str(params), float(force))
        if key not in self._cache:
            try:
                self._cache[key] = self.scene(params).solve(force=force)
            except ValueError as e:
                raise HarnessError(f"{params}: the state at force {force!r} N: {e}") from e
        return self._cache[key]


def close_rel(a: float, b: float, rel: float, abs_floor: float = 0.0) -> bool:
    return math.isfinite(a) and math.isfinite(b) and abs(a - b) <= max(rel * abs(b), abs_floor)


# ------------------------------------------------------------------ a rig around one node
# ForceEstimate.status constants (bfp_interfaces/msg/ForceEstimate.msg).
OK, PAST_FORCE_MAXIMUM, TIER_FALLBACK, NO_PRESSURE_YET, NO_SOLUTION, BAD_INPUT = range(6)
ESTIMATE_FIELDS = ("deflection", "force", "contact_radius", "stiffness", "tension", "curvature_radius",
                   "projection_length", "pressure", "tier", "error_bound", "force_error", "force_uncertainty",
                   "valid", "status", "message")


def cdr_header_stamp_ns(data: bytes) -> int:
    """The header stamp of a serialized message that starts with a
    std_msgs/Header (after the 4-byte encapsulation header, little endian)."""
    import struct

    assert data[:2] in (b"\x00\x01", b"\x00\x03"), data[:4]
    sec, nanosec = struct.unpack_from("<iI", data, 4)
    return sec * 1_000_000_000 + nanosec


def estimate_record(m) -> dict:
    """A ForceEstimate as a plain dict, with its stamp in ns."""
    d = {k: getattr(m, k) for k in ESTIMATE_FIELDS}
    d["stamp_ns"] = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
    d["frame_id"] = m.header.frame_id
    return d


def wrench_record(m) -> dict:
    f, t = m.wrench.force, m.wrench.torque
    return {"stamp_ns": m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec,
            "frame_id": m.header.frame_id, "force": (f.x, f.y, f.z), "torque": (t.x, t.y, t.z)}


def stiffness_record(m) -> dict:
    return {k: getattr(m, k) for k in ("pressure", "k_eq29", "k_eq29_uncertainty", "k_eq30", "k_evans", "tension",
                                       "cell_radius", "projection_length", "linear_range", "force_maximum")}


class Rig:
    """A fake instrument publishing into `namespace` from the peer, and
    collectors of the node's per-sample outputs there. Stamps are synthetic
    (unique), so each output is matched to its input by stamp."""

    def __init__(self, peer: Peer, namespace: str, joint: str = "piezo", extra_joints=(),
                 extra_first: bool = False, start_s: float = 1.7e9, rate: float = 1000.0):
        import fake_instrument as fi
        from bfp_interfaces.msg import ForceEstimate
        from geometry_msgs.msg import WrenchStamped

        self.peer = peer
        self.ns = namespace.rstrip("/")
        self.inst = fi.FakeInstrument(peer.node, joint=joint, extra_joints=extra_joints,
                                      extra_first=extra_first, namespace=namespace,
                                      clock=fi.SyntheticClock(int(start_s * 1e9), rate))
        self.estimates = peer.collect(ForceEstimate, f"{self.ns}/force/estimate", keep=estimate_record)
        self.wrenches = peer.collect(WrenchStamped, f"{self.ns}/force/wrench", keep=wrench_record)

    def wait_matched(self, timeout: float = 15.0) -> "Rig":
        """DDS matches on every topic, then an end-to-end probe: a reader that
        sees the node's writer does not mean the writer sees the reader yet
        (a volatile sample written before that match is gone for good)."""
        self.peer.wait_matched(timeout, publishers=[self.inst.piezo_pub, self.inst.pressure_pub],
                               subscriptions=[self.estimates, self.wrenches])
        probe_until_answered(self.inst, [self.estimates, self.wrenches], timeout)
        return self

    def estimates_for(self, stamps: Sequence[int], timeout: float = 20.0) -> List[dict]:
        """The estimates of these input stamps, in their order (waits for all)."""
        want = set(stamps)

        def have(items):
            return want <= {e["stamp_ns"] for e in items}

        missing = lambda: sorted(want - {e["stamp_ns"] for e in self.estimates.snapshot()})  # noqa: E731
        try:
            items = self.estimates.wait_for(have, timeout, f"estimates of {len(want)} samples")
        except HarnessError as e:
            raise HarnessError(f"{e}; {len(missing())} stamps without an estimate, first {missing()[:5]}")
        by = {}
        for e in items:
            by.setdefault(e["stamp_ns"], e)
        return [by[s] for s in stamps]

    def send(self, positions: Sequence[float], rate: float = 1000.0, timeout: float = 20.0) -> List[dict]:
        """Publish positions (paced) and return their estimates."""
        stamps = self.inst.stream(positions, rate)
        return self.estimates_for(stamps, timeout)

    def send_one(self, position: float, timeout: float = 10.0) -> dict:
        s = self.inst.publish_position(position)
        return self.estimates_for([s], timeout)[0]

    def set_pressure(self, fluid_pressure: float, expect: Optional[float] = None, timeout: float = 10.0,
                     probe: float = 0.0) -> dict:
        """Publish a pressure and wait until the node uses it: the two topics
        are separate DDS streams with no order between them, so a piezo
        sample sent right after may be estimated before the pressure arrives.
        Probes with piezo samples at `probe` until an estimate has pressure
        `expect` (default: fluid_pressure) and no NO_PRESSURE_YET; returns it."""
        want = fluid_pressure if expect is None else expect
        self.inst.publish_pressure(fluid_pressure)
        deadline = time.monotonic() + timeout
        seen = []
        while time.monotonic() < deadline:
            e = self.send_one(probe, timeout=max(0.1, deadline - time.monotonic()))
            seen.append((e["pressure"], e["status"]))
            if abs(e["pressure"] - want) <= 1e-9 * abs(want) and e["status"] != NO_PRESSURE_YET:
                return e
            time.sleep(0.01)
        raise HarnessError(f"pressure {fluid_pressure} not in use after {timeout} s "
                           f"(expected dp {want}); (pressure, status) seen: {seen[-5:]}")

    def garbage(self, kind: str, timeout: float = 10.0) -> Optional[dict]:
        """Publish one garbage message; its estimate for piezo garbage."""
        import fake_instrument as fi

        s = self.inst.publish_garbage(kind)
        if kind in fi.PIEZO_GARBAGE:
            return self.estimates_for([s], timeout)[0]
        return None

    def close(self):
        for x in (self.estimates, self.wrenches, self.inst.piezo_pub, self.inst.pressure_pub):
            try:
                self.peer.destroy(x)
            except Exception:
                pass


PROBE_SEC = 1  # probe samples carry stamps 1 s + k ns: outside every stream's stamps


def is_probe(stamp_ns: int) -> bool:
    return stamp_ns // 1_000_000_000 == PROBE_SEC


def stamp_of(item) -> int:
    """The stamp of a collected item: an estimate record, a (stamp, ...)
    tuple or a bare stamp."""
    if isinstance(item, dict):
        return item["stamp_ns"]
    if isinstance(item, tuple):
        return item[0]
    return item


def probe_until_answered(inst, collectors, timeout: float = 15.0, position: float = 0.0) -> int:
    """Publish probe piezo samples (stamps PROBE_SEC s + k ns) every 0.25 s
    until every collector (of the node's per-sample outputs) got one of them.
    Returns the probes sent. After it, the node's writers have matched those
    readers."""
    if isinstance(collectors, Collector):
        collectors = [collectors]
    deadline = time.monotonic() + timeout
    sent = set()
    while time.monotonic() < deadline:
        st = PROBE_SEC * 1_000_000_000 + len(sent)
        inst.publish_position(position, stamp_ns=st)
        sent.add(st)
        end = time.monotonic() + min(0.25, max(0.01, deadline - time.monotonic()))
        while time.monotonic() < end:
            if all(any(stamp_of(x) in sent for x in c.snapshot()) for c in collectors):
                return len(sent)
            time.sleep(0.01)
    raise HarnessError(f"not every output answered any of {len(sent)} probe samples within {timeout} s: "
                       + ", ".join(f"{c.name}: {sum(1 for x in c.snapshot() if stamp_of(x) in sent)}"
                                   for c in collectors))


def probe(peer: Peer, namespace: str, collectors, timeout: float = 15.0) -> int:
    """probe_until_answered() from a temporary publisher of the peer (for
    tests whose stream comes from a fake-instrument process)."""
    import fake_instrument as fi

    inst = fi.FakeInstrument(peer.node, namespace=namespace)
    try:
        if not inst.wait_for_subscribers(timeout=timeout, pressure=False):
            raise HarnessError(f"nobody subscribes {namespace}/piezo/position")
        return probe_until_answered(inst, collectors, timeout)
    finally:
        peer.destroy(inst.piezo_pub)
        peer.destroy(inst.pressure_pub)


def tolerance(ref_force: float, estimate: dict) -> float:
    """Allowed |force - reference|: relative 1e-6 or the estimate's
    error_bound (relative, ForceEstimate.msg), whichever is larger; an
    absolute floor of 1e-18 N (1e-6 pN) for forces near zero."""
    eb = estimate["error_bound"]
    rel = max(1e-6, eb if math.isfinite(eb) else 0.0)
    return max(rel * abs(ref_force), 1e-18)


def compare_with_reference(estimates: Sequence[dict], displacements: Sequence[float], refs: Sequence[dict],
                           series_stiffness: float = 0.0, contact: bool = True) -> List[str]:
    """Problems (empty = none) of estimates against `bfp solve` results for
    the same displacements: valid ones must match the force and the cell's
    own deflection (and the contact radius, unless contact=False) within
    tolerance(); where bfp solve finds no solution the estimate must be
    invalid; past the force maximum the status must say so."""
    problems = []
    for e, x, r in zip(estimates, displacements, refs):
        where = f"X={x!r}"
        if r["_rc"] != 0 or "force" not in r:
            if e["valid"]:
                problems.append(f"{where}: bfp solve found none ({r.get('error') or r['_stderr']}) "
                                f"but the estimate is valid with force {e['force']!r}")
            elif e["status"] not in (NO_SOLUTION, PAST_FORCE_MAXIMUM, BAD_INPUT):
                problems.append(f"{where}: invalid with status {e['status']}, expected NO_SOLUTION or "
                                f"PAST_FORCE_MAXIMUM")
            continue
        if r.get("past_force_maximum"):
            if e["status"] != PAST_FORCE_MAXIMUM:
                problems.append(f"{where}: past the force maximum but status {e['status']} ({e['message']})")
            if not e["valid"]:
                continue
        if not e["valid"]:
            problems.append(f"{where}: bfp solve gives {r['force']!r} N but the estimate is invalid: "
                            f"status {e['status']} {e['message']!r}")
            continue
        tol = tolerance(r["force"], e)
        if not abs(e["force"] - r["force"]) <= tol:
            problems.append(f"{where}: force {e['force']!r} vs bfp solve {r['force']!r} "
                            f"(|diff| {abs(e['force'] - r['force']):.3e} > {tol:.3e}; tier {e['tier']}, "
                            f"error_bound {e['error_bound']!r})")
        if contact:
            rel = max(1e-6, e["error_bound"] if math.isfinite(e["error_bound"]) else 0.0)
            if not abs(e["contact_radius"] - r["contact_radius"]) <= max(rel * abs(r["contact_radius"]), 1e-15):
                problems.append(f"{where}: contact_radius {e['contact_radius']!r} vs bfp solve "
                                f"{r['contact_radius']!r} (relative {abs(e['contact_radius'] / r['contact_radius'] - 1) if r['contact_radius'] else math.inf:.2e}; "
                                f"tier {e['tier']}, error_bound {e['error_bound']!r})")
        # The cell's own deflection: X - f/k with a series transducer.
        dtol = max(1e-6 * abs(r["deflection"]), 1e-15) + (tol / series_stiffness if series_stiffness else 0.0)
        if not abs(e["deflection"] - r["deflection"]) <= dtol:
            problems.append(f"{where}: deflection {e['deflection']!r} vs bfp solve {r['deflection']!r}")
    return problems


def error_bound_problems(estimates: Sequence[dict], refs: Sequence[dict], slack: float = 2e-8) -> List[str]:
    """ForceEstimate.error_bound is "a bound on the relative force error of
    the tier used" (ForceEstimate.msg): for every valid estimate,
    |force - exact| / |exact| <= error_bound (+ slack for the reference's own
    solver tolerance, 1e-10 x 100)."""
    problems = []
    for e, r in zip(estimates, refs):
        if not e["valid"] or "force" not in r or abs(r["force"]) < 1e-18:  # relative: undefined at 0
            continue
        rel = abs(e["force"] - r["force"]) / abs(r["force"])
        if not rel <= e["error_bound"] + slack:
            problems.append(f"tier {e['tier']}: relative force error {rel:.3e} > error_bound "
                            f"{e['error_bound']:.3e} (force {e['force']!r}, exact {r['force']!r})")
    return problems
