"""Smoke test of bfp_force_node against real rclpy, end to end in one run:
graph (node, topics and service with their ROS type names), one estimate
and one wrench per valid sample, bad input reported and never valid, the
stiffness service (latest pressure, refused pressure), parameters (list,
describe, get, set, refused with a reason), a recording started at run time
through the `record` parameter, SIGINT -> exit 0, and both recordings read
back with mcap-ros2-support.

Runs inside scripts/netns-run.sh (loopback only), on a domain of its own,
with the release binary (built here if missing). The full suite is the other
test_node_*.py files; this one is the node author's quick check.
"""
from __future__ import annotations

import math
import os
import signal
import subprocess
import threading
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
NODE = ROOT / "target" / "release" / "bfp_force_node"
DOMAIN = 183
READY = "bfp_force_node: ready"


def wait(pred, timeout, what):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return
        time.sleep(0.02)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


@pytest.fixture(scope="module")
def node_bin():
    if not NODE.exists():
        subprocess.run(["cargo", "build", "--release", "--quiet", "--bin", "bfp_force_node"],
                       cwd=ROOT, check=True, timeout=1800)
    return NODE


class Node:
    def __init__(self, args, log: Path):
        env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                   ROS_DISTRO="kilted")
        self.log = log
        self.proc = subprocess.Popen(["env", "--default-signal=INT", *map(str, args)], env=env,
                                     stdout=open(log, "w"), stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, start_new_session=True)
        wait(lambda: READY in log.read_text() or self.proc.poll() is not None, 30, "the ready line")
        assert self.proc.poll() is None, log.read_text()

    def stop(self, sig=signal.SIGINT):
        self.proc.send_signal(sig)
        try:
            return self.proc.wait(15)
        finally:
            if self.proc.poll() is None:
                os.killpg(self.proc.pid, signal.SIGKILL)


@pytest.fixture()
def peer():
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    ctx = Context()
    rclpy.init(context=ctx, domain_id=DOMAIN, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("smoke_peer", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    stop = threading.Event()

    def spin():
        while not stop.is_set() and ctx.ok():
            ex.spin_once(timeout_sec=0.05)

    t = threading.Thread(target=spin, daemon=True)
    t.start()
    yield node
    stop.set()
    t.join(5)
    ex.shutdown(timeout_sec=1)
    node.destroy_node()
    rclpy.shutdown(context=ctx)


def call(node, srv, name, request, timeout=10.0):
    client = node.create_client(srv, name)
    try:
        assert client.wait_for_service(timeout_sec=timeout), f"service {name}"
        done = threading.Event()
        fut = client.call_async(request)
        fut.add_done_callback(lambda _f: done.set())
        assert done.wait(timeout), f"no answer from {name}"
        return fut.result()
    finally:
        node.destroy_client(client)


def read_bag(path: Path):
    """{topic: [(mcap message, decoded ROS message)]} (mcap-ros2-support)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, channel, message, ros_msg in reader.iter_decoded_messages():
            out.setdefault(channel.topic, []).append((message, ros_msg))
    return out


@pytest.mark.timeout(150)
def test_node_end_to_end(node_bin, peer, tmp_path):
    from bfp_interfaces.msg import ForceEstimate, Stiffness
    from bfp_interfaces.srv import RecomputeStiffness
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import WrenchStamped
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters, SetParameters
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import FluidPressure, JointState

    bag1, bag2 = tmp_path / "start.mcap", tmp_path / "runtime.mcap"
    node = Node([node_bin, "--record", bag1, "--ros-args", "-p", "tier:=table"], tmp_path / "node.log")
    log = lambda: (tmp_path / "node.log").read_text()[-3000:]  # noqa: E731
    rel = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE)
    latched = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    got = {"est": [], "wr": [], "st": [], "diag": []}
    lock = threading.Lock()

    def keep(k):
        def cb(m):
            with lock:
                got[k].append(m)
        return cb

    peer.create_subscription(ForceEstimate, "force/estimate", keep("est"), rel)
    peer.create_subscription(WrenchStamped, "force/wrench", keep("wr"), rel)
    peer.create_subscription(Stiffness, "stiffness", keep("st"), latched)
    peer.create_subscription(DiagnosticArray, "/diagnostics", keep("diag"), QoSProfile(depth=10))
    pj = peer.create_publisher(JointState, "piezo/position", rel)
    pp = peer.create_publisher(FluidPressure, "pipette/pressure", rel)

    # Graph: the node, its topics and its service, with ROS type names.
    want = {
        "/piezo/position": "sensor_msgs/msg/JointState",
        "/pipette/pressure": "sensor_msgs/msg/FluidPressure",
        "/force/estimate": "bfp_interfaces/msg/ForceEstimate",
        "/force/wrench": "geometry_msgs/msg/WrenchStamped",
        "/stiffness": "bfp_interfaces/msg/Stiffness",
        "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
    }
    wait(lambda: "bfp_force_node" in peer.get_node_names(), 20, "the node in the graph")
    wait(lambda: all(t in dict(peer.get_topic_names_and_types()) for t in want), 20, "the topics")
    types = dict(peer.get_topic_names_and_types())
    for t, ty in want.items():
        assert ty in types[t], (t, types[t])
    wait(lambda: ("/recompute_stiffness", ["bfp_interfaces/srv/RecomputeStiffness"])
         in peer.get_service_names_and_types(), 20, "the service")
    wait(lambda: pj.get_subscription_count() > 0 and pp.get_subscription_count() > 0, 20, "input matches")
    wait(lambda: len(got["st"]) > 0, 20, "the stiffness at start")
    st0 = got["st"][-1]
    assert math.isclose(st0.pressure, 245.16625) and st0.k_eq29 > 0 and st0.linear_range > 0

    # Samples: one estimate each, stamped with the input's stamp; wrench for valid ones only.
    p = FluidPressure()
    p.fluid_pressure = 300.0
    pp.publish(p)
    wait(lambda: any(math.isclose(s.pressure, 300.0) for s in got["st"]), 20, "the stiffness at 300 Pa")
    n = 50
    for i in range(n):
        m = JointState()
        m.header.stamp.sec, m.header.stamp.nanosec = 1000 + i, 7
        m.name, m.position = ["piezo"], [2e-9 * i]
        pj.publish(m)
    bad = [([float("nan")], ["piezo"]), ([], []), ([float("inf")], ["piezo"])]
    for pos, names in bad:
        m = JointState()
        m.header.stamp.sec = 5000
        m.name, m.position = names, pos
        pj.publish(m)
    wait(lambda: len(got["est"]) >= n + len(bad), 20, f"{n + len(bad)} estimates")
    est = got["est"]
    assert [e.header.stamp.sec for e in est[:n]] == list(range(1000, 1000 + n))
    assert all(e.valid and e.status == ForceEstimate.OK and math.isclose(e.pressure, 300.0) for e in est[:n])
    assert all(not e.valid and e.status == ForceEstimate.BAD_INPUT and e.message for e in est[n:n + 3])
    forces = [e.force for e in est[:n]]
    assert forces == sorted(forces) and forces[-1] > 0
    wait(lambda: len(got["wr"]) >= n, 10, "wrenches")
    assert len(got["wr"]) == n
    assert [w.wrench.force.z for w in got["wr"]] == forces

    # Service: latest pressure (0), a refused pressure, an explicit one.
    r = call(peer, RecomputeStiffness, "/recompute_stiffness", RecomputeStiffness.Request(pressure=0.0))
    assert r.success and math.isclose(r.pressure, 300.0) and r.k_eq29 > st0.k_eq29, r
    r = call(peer, RecomputeStiffness, "/recompute_stiffness", RecomputeStiffness.Request(pressure=-1.0))
    assert not r.success and "positive" in r.message and math.isnan(r.k_eq29)
    r = call(peer, RecomputeStiffness, "/recompute_stiffness", RecomputeStiffness.Request(pressure=245.16625))
    assert r.success and math.isclose(r.k_eq29, st0.k_eq29, rel_tol=1e-12)

    # Parameters.
    fq = "/bfp_force_node"
    r = call(peer, ListParameters, f"{fq}/list_parameters", ListParameters.Request())
    assert {"tier", "pipette_radius", "record", "use_sim_time"} <= set(r.result.names)
    r = call(peer, DescribeParameters, f"{fq}/describe_parameters", DescribeParameters.Request(names=["pipette_radius"]))
    assert r.descriptors[0].type == ParameterType.PARAMETER_DOUBLE and "pipette" in r.descriptors[0].description
    r = call(peer, GetParameters, f"{fq}/get_parameters", GetParameters.Request(names=["tier", "cell_radius"]))
    assert r.values[0].string_value == "table" and r.values[1].double_value == 3.0e-6

    def param(name, **v):
        return Parameter(name=name, value=ParameterValue(**v))

    r = call(peer, SetParameters, f"{fq}/set_parameters", SetParameters.Request(parameters=[
        param("pipette_radius", type=ParameterType.PARAMETER_DOUBLE, double_value=4e-6),
        param("tier", type=ParameterType.PARAMETER_STRING, string_value="exact"),
        param("record", type=ParameterType.PARAMETER_STRING, string_value=str(bag2)),
    ]))
    assert not r.results[0].successful and "cell_radius" in r.results[0].reason
    assert r.results[1].successful and r.results[2].successful, [x.reason for x in r.results]
    r = call(peer, GetParameters, f"{fq}/get_parameters", GetParameters.Request(names=["pipette_radius", "tier"]))
    assert r.values[0].double_value == 1.25e-6 and r.values[1].string_value == "exact"
    k = len(got["est"])
    m = JointState()
    m.header.stamp.sec = 7000
    m.name, m.position = ["piezo"], [5e-8]
    pj.publish(m)
    wait(lambda: len(got["est"]) > k, 10, "an estimate after the set")
    assert got["est"][-1].tier == "exact" and got["est"][-1].valid

    # SIGINT: exit 0, both recordings finished and readable.
    assert node.stop() == 0, log()
    first, second = read_bag(bag1), read_bag(bag2)
    assert len(first["/piezo/position"]) == n + len(bad), log()
    assert len(first["/force/estimate"]) == n + len(bad)
    assert len(first["/force/wrench"]) == n
    assert "/stiffness" in first and "/pipette/pressure" in first
    assert [m.header.stamp.sec for _, m in first["/force/estimate"]][:n] == list(range(1000, 1000 + n))
    assert [r.publish_time for r, _ in first["/piezo/position"]][:n] == [(1000 + i) * 10**9 + 7 for i in range(n)]
    assert len(second["/force/estimate"]) == 1 and second["/force/estimate"][0][1].tier == "exact"
    assert second["/force/estimate"][0][0].publish_time == 7000 * 10**9
