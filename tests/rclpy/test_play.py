"""`bfp play` (issue 23) against real rclpy: recordings written here with the
`mcap` writer (exact payloads, log times and offered QoS) are played and
received by rclpy subscriptions with raw=True, so the bytes compared are the
ones on the wire.

- every message arrives, byte for byte as recorded, in order per topic, at
  about the recorded pace (generous bounds: 0.5x..3x), from two files merged
  by log time;
- `--clock HZ --rate R`: /clock values stay inside the recording's time
  range and rise through it, the ticks at about HZ of wall time;
- the graph: /clock only as rosgraph_msgs/msg/Clock (the player runs no
  ros2-client Spinner, whose /clock reader is typed builtin_interfaces/Time),
  each topic with its recorded type, reliability and durability; `--loop`
  plays pass after pass with the clock jumping back; SIGINT and SIGTERM end
  it with exit 0 and the final line;
- bad input: exit 2 and one line on stderr naming the problem.
"""
from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path

import pytest

import node_harness as nh

DOMAIN = 232
T0 = 1_700_000_000 * 10**9  # the recordings' first log time (ns)
PIEZO, PRESSURE = "/piezo/position", "/pipette/pressure"
LATCHED, LOSSY = "/play/latched", "/play/lossy"
N_PIEZO, PIEZO_DT = 200, 10_000_000  # 100 Hz for 2 s
N_PRESSURE, PRESSURE_DT = 20, 100_000_000  # 10 Hz
VENV_SHARE = Path(__file__).resolve().parents[2] / ".venv" / "share"

# offered_qos_profiles as rosbag2 writes them: rmw enums as integers, or
# (newer rosbag2) as names.
RELIABLE_1000 = ("- history: 1\n  depth: 1000\n  reliability: 1\n  durability: 2\n  deadline:\n    sec: 0\n"
                 "    nsec: 0\n  lifespan:\n    sec: 0\n    nsec: 0\n  liveliness: 1\n"
                 "  liveliness_lease_duration:\n    sec: 0\n    nsec: 0\n  avoid_ros_namespace_conventions: false\n")
LATCHED_QOS = "- history: keep_last\n  depth: 1\n  reliability: reliable\n  durability: transient_local\n"
LOSSY_QOS = "- history: keep_last\n  depth: 5\n  reliability: best_effort\n  durability: volatile\n"


def schema_text(pkg: str, name: str) -> bytes:
    # Only the schema's name matters to bfp play; the .msg text is there
    # so that the files are what rosbag2 would write for these types.
    p = VENV_SHARE / pkg / "msg" / f"{name}.msg"
    return p.read_bytes() if p.exists() else b""


def write_mcap(path: Path, channels: dict, messages: list) -> list:
    """channels: topic -> (type "pkg/msg/T", qos YAML); messages: (topic,
    log_time_ns, ros message) in any order. Returns [(topic, log_time,
    payload)] as written."""
    from mcap.writer import Writer
    from rclpy.serialization import serialize_message

    written = []
    with path.open("wb") as f:
        w = Writer(f)
        w.start(profile="ros2", library="test_play")
        ids = {}
        for topic, (type_name, qos) in channels.items():
            pkg, _, name = type_name.split("/")
            sid = w.register_schema(type_name, "ros2msg", schema_text(pkg, name))
            ids[topic] = w.register_channel(topic, "cdr", sid, {"offered_qos_profiles": qos})
        for seq, (topic, log_time, msg) in enumerate(messages):
            payload = serialize_message(msg)
            w.add_message(ids[topic], log_time=log_time, data=payload, publish_time=log_time, sequence=seq)
            written.append((topic, log_time, payload))
        w.finish()
    return written


def stamp(ns: int):
    from builtin_interfaces.msg import Time

    return Time(sec=ns // 10**9, nanosec=ns % 10**9)


@pytest.fixture(scope="module")
def recordings(tmp_path_factory):
    """a.mcap: the piezo at 100 Hz for 2 s; b.mcap: the pressure at 10 Hz
    over the same span (merged by log time when both are played);
    loop.mcap: a transient-local and a best-effort topic over 0.5 s."""
    from sensor_msgs.msg import FluidPressure, JointState
    from std_msgs.msg import String

    d = tmp_path_factory.mktemp("play")
    piezo = []
    for i in range(N_PIEZO):
        m = JointState()
        m.header.stamp = stamp(T0 + i * PIEZO_DT)
        m.header.frame_id = "piezo"
        m.name = ["piezo"]
        m.position = [i * 1e-9]
        piezo.append((PIEZO, T0 + i * PIEZO_DT, m))
    pressure = []
    for i in range(N_PRESSURE):
        m = FluidPressure()
        m.header.stamp = stamp(T0 + 5_000_000 + i * PRESSURE_DT)
        m.header.frame_id = "pipette"
        m.fluid_pressure = 245.0 + i
        m.variance = 0.25
        pressure.append((PRESSURE, T0 + 5_000_000 + i * PRESSURE_DT, m))
    a = write_mcap(d / "a.mcap", {PIEZO: ("sensor_msgs/msg/JointState", RELIABLE_1000)}, piezo)
    # Empty offered_qos_profiles: played reliable, volatile, keep last 1000.
    b = write_mcap(d / "b.mcap", {PRESSURE: ("sensor_msgs/msg/FluidPressure", "")}, pressure)
    loop = []
    for i in range(10):
        t = T0 + i * 50_000_000
        loop.append((LATCHED, t, String(data=f"latched {i}")))
        loop.append((LOSSY, t + 1_000_000, String(data=f"lossy {i}")))
    c = write_mcap(d / "loop.mcap", {LATCHED: ("std_msgs/msg/String", LATCHED_QOS),
                                     LOSSY: ("std_msgs/msg/String", LOSSY_QOS)}, loop)
    return {"dir": d, "a": d / "a.mcap", "b": d / "b.mcap", "loop": d / "loop.mcap",
            "written": {"a": a, "b": b, "loop": c}}


def play(binaries, *args) -> subprocess.Popen:
    env = dict(__import__("os").environ, ROS_DOMAIN_ID=str(DOMAIN), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    return subprocess.Popen([str(binaries["bfp"]), "play", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, start_new_session=True)


def finish(p: subprocess.Popen, timeout: float = 60.0):
    try:
        out, err = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        p.kill()
        out, err = p.communicate()
        raise AssertionError(f"bfp play did not end within {timeout} s: {err}")
    return p.returncode, out, err


def best_effort(depth: int = 1000):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)


def clock_value(m) -> int:
    return m.clock.sec * 10**9 + m.clock.nanosec


@pytest.mark.timeout(90)
def test_every_message_arrives_as_recorded_in_order_at_the_recorded_pace(binaries, peer, recordings):
    from sensor_msgs.msg import FluidPressure, JointState

    piezo = peer.collect(JointState, PIEZO, keep=bytes, raw=True)
    pressure = peer.collect(FluidPressure, PRESSURE, keep=bytes, raw=True)
    try:
        p = play(binaries, recordings["a"], recordings["b"], "--wait-for-subscribers", "1")
        rc, out, err = finish(p)
        assert rc == 0, err
        # The final line counts what was sent per topic.
        assert out.strip().splitlines()[-1] == (
            f"bfp play: sent {N_PIEZO + N_PRESSURE} messages ({PIEZO} {N_PIEZO}, {PRESSURE} {N_PRESSURE})"), out
        piezo.wait_count(N_PIEZO, 20)
        pressure.wait_count(N_PRESSURE, 20)
        want_piezo = [x[2] for x in recordings["written"]["a"]]
        want_pressure = [x[2] for x in recordings["written"]["b"]]
        got_piezo, got_pressure = piezo.snapshot(), pressure.snapshot()
        # Byte for byte and in order (the recorded sequence; nothing twice).
        assert got_piezo == want_piezo
        assert got_pressure == want_pressure
        # The pace: the piezo's 1.99 s of log time take about as long.
        span = (piezo.times[-1] - piezo.times[0]) * 1e-9
        expected = (N_PIEZO - 1) * PIEZO_DT * 1e-9
        assert 0.5 * expected <= span <= 3 * expected, span
        # The files are merged by log time: the pressure (file b) is not
        # played after the piezo (file a) but through it.
        first_pressure, last_piezo = pressure.times[0], piezo.times[-1]
        assert first_pressure < last_piezo - 0.5e9, (first_pressure - piezo.times[0]) * 1e-9
    finally:
        peer.destroy(piezo)
        peer.destroy(pressure)


@pytest.mark.timeout(90)
def test_clock_rises_through_the_recordings_time_at_about_hz(binaries, peer, recordings):
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import FluidPressure

    hz, rate = 50.0, 4.0
    clock = peer.collect(Clock, "/clock", qos=best_effort(), keep=clock_value)
    pressure = peer.collect(FluidPressure, PRESSURE, keep=bytes, raw=True)
    try:
        # The /clock reader is not counted by --wait-for-subscribers; the
        # delay lets it match too.
        p = play(binaries, recordings["a"], recordings["b"], "--topics", PRESSURE, "--clock", hz,
                 "--rate", rate, "--wait-for-subscribers", "1", "--delay", "1")
        rc, out, err = finish(p)
        assert rc == 0, err
        last = out.strip().splitlines()[-1]
        assert last.startswith(f"bfp play: sent {N_PRESSURE} messages ({PRESSURE} {N_PRESSURE}), "), last
        pressure.wait_count(N_PRESSURE, 20)
        assert pressure.snapshot() == [x[2] for x in recordings["written"]["b"]]
        values, times = clock.snapshot(), list(clock.times)
        log_times = [x[1] for x in recordings["written"]["b"]]
        first, last_log = log_times[0], log_times[-1]
        assert values, "no /clock received"
        # Recording time, never outside the recording, rising through it.
        assert all(first <= v <= last_log for v in values), (values[:3], values[-3:])
        assert values == sorted(values), values
        assert values[0] <= first + 0.2e9 and values[-1] >= last_log - 0.2e9, (values[0], values[-1])
        # The ticks (the values that are no message's log time: those come
        # before each message) at about hz of wall time; at --rate 4 the
        # pressure's 1.9 s of recording take about 0.475 s.
        wall = (times[-1] - times[0]) * 1e-9
        expected = (last_log - first) * 1e-9 / rate
        assert 0.5 * expected <= wall <= 3 * expected, wall
        ticks = sum(1 for v in values if v not in set(log_times))
        assert 0.4 * hz <= ticks / wall <= 3 * hz, (ticks, wall)
        # Each message's own clock value went out (best effort: most arrive).
        assert sum(1 for t in log_times if t in set(values)) >= N_PRESSURE // 2, values
    finally:
        peer.destroy(clock)
        peer.destroy(pressure)


@pytest.mark.timeout(90)
def test_graph_qos_loop_and_sigint(binaries, peer, recordings):
    from rosgraph_msgs.msg import Clock
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
    from std_msgs.msg import String

    clock = peer.collect(Clock, "/clock", qos=best_effort(), keep=clock_value)
    lossy = peer.collect(String, LOSSY, qos=best_effort(), keep=lambda m: m.data)
    p = play(binaries, recordings["loop"], "--loop", "--clock")
    try:
        node = peer.node

        def graph():
            return dict(node.get_topic_names_and_types())

        peer.wait_graph(lambda: all(t in graph() for t in ("/clock", LATCHED, LOSSY)), 20, "the player's topics")
        # A latched (transient local) topic: a subscriber joining late still
        # gets the last sample, as from the recording node.
        late = peer.collect(String, LATCHED, qos=nh.reliable_qos(depth=1, transient_local=True),
                            keep=lambda m: m.data)
        g = graph()
        assert g["/clock"] == ["rosgraph_msgs/msg/Clock"], g
        assert g[LATCHED] == ["std_msgs/msg/String"] and g[LOSSY] == ["std_msgs/msg/String"], g
        # A ROS node of its own name in the graph (ros_discovery_info), its
        # endpoints under it.
        peer.wait_graph(lambda: ("bfp_play", "/") in node.get_node_names_and_namespaces(), 10, "node bfp_play")
        offered = {t: [i for i in node.get_publishers_info_by_topic(t) if i.node_name == "bfp_play"]
                   for t in ("/clock", LATCHED, LOSSY)}
        assert all(len(v) == 1 for v in offered.values()), offered
        q = {t: v[0].qos_profile for t, v in offered.items()}
        assert q["/clock"].reliability == ReliabilityPolicy.BEST_EFFORT
        assert q["/clock"].durability == DurabilityPolicy.VOLATILE
        assert q[LATCHED].reliability == ReliabilityPolicy.RELIABLE
        assert q[LATCHED].durability == DurabilityPolicy.TRANSIENT_LOCAL
        assert q[LOSSY].reliability == ReliabilityPolicy.BEST_EFFORT
        assert q[LOSSY].durability == DurabilityPolicy.VOLATILE
        # Looping: the 0.5 s recording (a pass every 0.5 s) played several
        # times over; the clock jumps back at each new pass.
        lossy.wait_for(lambda xs: xs.count("lossy 9") >= 3, 30, "three passes")
        clock.wait_for(lambda vs: sum(1 for a, b in zip(vs, vs[1:]) if b < a) >= 2, 20, "the clock jumping back")
        late.wait_for(lambda xs: len(xs) >= 1, 10, "the latched sample")
        # Within a pass the clock stays in the recording's time, then on
        # through its period (the span plus the mean gap) before the jump.
        assert all(T0 <= v <= T0 + 500_000_000 for v in clock.snapshot()), clock.snapshot()[:5]
        p.send_signal(signal.SIGINT)
        rc, out, err = finish(p, 15)
        assert rc == 0, err
        last = out.strip().splitlines()[-1]
        assert last.startswith("bfp play: sent ") and "passes" in last and last.endswith("stopped by a signal"), last
    finally:
        if p.poll() is None:
            p.kill()
        peer.destroy(clock)
        peer.destroy(lossy)


@pytest.mark.timeout(60)
def test_sigterm_stops_cleanly_mid_recording(binaries, peer, recordings):
    from sensor_msgs.msg import JointState

    piezo = peer.collect(JointState, PIEZO, keep=bytes, raw=True)
    try:
        p = play(binaries, recordings["a"], "--rate", "0.1", "--wait-for-subscribers", "1")
        piezo.wait_count(3, 20)
        t = time.monotonic()
        p.send_signal(signal.SIGTERM)
        rc, out, err = finish(p, 15)
        assert rc == 0, err
        assert time.monotonic() - t < 10
        last = out.strip().splitlines()[-1]
        assert last.endswith("stopped by a signal") and f"{PIEZO} " in last, last
        sent = int(last.split(f"{PIEZO} ")[1].split(")")[0])
        assert 3 <= sent < N_PIEZO, last
        # What was sent arrived (the linger), and nothing more.
        piezo.wait_count(sent, 10)
        assert piezo.snapshot() == [x[2] for x in recordings["written"]["a"]][:sent]
    finally:
        peer.destroy(piezo)


def test_bad_input_is_exit_2_with_one_line(binaries, recordings, tmp_path):
    truncated = tmp_path / "truncated.mcap"
    data = recordings["a"].read_bytes()
    truncated.write_bytes(data[: len(data) // 2])
    cases = [
        ([tmp_path / "missing.mcap"], "missing.mcap"),
        ([truncated], "truncated.mcap"),
        ([recordings["a"], "--topics", "/nope"], "--topics /nope: not in the recording"),
        ([recordings["a"], "--rate", "0"], "--rate 0: must be > 0"),
        ([recordings["a"], "--rate", "-2"], "--rate -2: must be > 0"),
        ([recordings["a"], "--clock", "0"], "--clock 0 Hz"),
        ([recordings["a"], "--delay", "-1"], "--delay -1"),
    ]
    for args, what in cases:
        p = play(binaries, *args)
        rc, out, err = finish(p, 30)
        lines = err.strip().splitlines()
        assert rc == 2 and len(lines) == 1, (args, rc, err)
        assert lines[0].startswith("bfp: ") and what in lines[0], (args, lines)
