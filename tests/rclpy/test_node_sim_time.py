"""ROS time: with `use_sim_time: true` the node's own stamps and its 1 Hz
period follow `/clock` (rosgraph_msgs/msg/Clock from an rclpy publisher with
rclcpp's ClockQoS, here running at twice the wall rate from 5000 s), a jump
back (a looping bag) restarts them there with nothing stamped from the old
time line afterwards, estimates keep their input's stamp, and the graph shows
`/clock` with its one right type (no builtin_interfaces/msg/Time reader of
ros2-client's Spinner)."""
import signal
import statistics
import threading
import time

import pytest

import node_harness as nh

DOMAIN = 221
NS = "/sim"


class ClockPublisher:
    """/clock at `speed` times the wall rate from `start_s`, every 25 ms."""

    def __init__(self, peer, start_s: float, speed: float = 2.0):
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock

        qos = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.VOLATILE)
        self.pub = peer.node.create_publisher(Clock, "/clock", qos)
        self.Clock = Clock
        self.speed = speed
        self._lock = threading.Lock()
        self.jump(start_s)
        self._stop = False
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def jump(self, to_s: float):
        with self._lock:
            self.origin = (time.monotonic(), to_s)

    def now_s(self) -> float:
        with self._lock:
            wall0, sim0 = self.origin
        return sim0 + (time.monotonic() - wall0) * self.speed

    def _run(self):
        while not self._stop:
            t = self.now_s()
            msg = self.Clock()
            msg.clock.sec = int(t)
            msg.clock.nanosec = int((t - int(t)) * 1e9)
            self.pub.publish(msg)
            time.sleep(0.025)

    def stop(self):
        self._stop = True
        self._thread.join(2)


def secs(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


@pytest.mark.timeout(180)
def test_the_nodes_own_stamps_follow_clock_and_restart_on_a_jump_back(start_node, peer, tmp_path):
    from bfp_interfaces.msg import Stiffness
    from bfp_interfaces.srv import RecomputeStiffness
    from diagnostic_msgs.msg import DiagnosticArray

    diags = peer.collect(DiagnosticArray, "/diagnostics", qos=nh.reliable_qos(10),
                         keep=lambda m: (secs(m.header.stamp), time.monotonic(),
                                         {kv.key: kv.value for kv in m.status[0].values},
                                         m.status[0].hardware_id))
    stiff = peer.collect(Stiffness, f"{NS}/stiffness", qos=nh.reliable_qos(1, transient_local=True),
                         keep=lambda m: secs(m.header.stamp))
    params = nh.write_params(tmp_path / "sim.yaml", "bfp_pull", use_sim_time=True, hardware_id="rig7_pipette")
    node = start_node(params, namespace=NS)
    # Before any /clock: ROS time 0 (and the 1 Hz reports stand still, as
    # rclcpp's timers on ROS time do: the one at start came before the match).
    first = stiff.wait_count(1, 15)[0]
    assert first == 0.0, first

    clock = ClockPublisher(peer, 5000.0, speed=2.0)
    try:
        got = diags.wait_for(lambda xs: sum(1 for x in xs if x[0] >= 5000.0) >= 6, 30,
                             "six diagnostics on /clock's time")
        on_clock = [x for x in got if x[0] >= 5000.0]
        assert all(x[3] == "rig7_pipette" for x in got), "hardware_id names the instrument"
        assert all(5000.0 <= x[0] <= clock.now_s() + 1 for x in on_clock), on_clock
        # The 1 Hz period is 1 s of /clock: two reports per wall second here.
        steps = [b[0] - a[0] for a, b in zip(on_clock, on_clock[1:])]
        assert 0.9 <= statistics.median(steps) <= 1.1, steps
        walls = [b[1] - a[1] for a, b in zip(on_clock, on_clock[1:])]
        assert statistics.median(walls) < 0.8, f"paced by the wall clock? {walls}"
        # A stiffness report is stamped on /clock too.
        r = peer.call(RecomputeStiffness, f"{NS}/recompute_stiffness", RecomputeStiffness.Request(pressure=300.0))
        assert r.success, r.message
        st = stiff.wait_for(lambda xs: any(x >= 5000.0 for x in xs), 10, "a stiffness on /clock")
        assert max(st) <= clock.now_s() + 1
        # Estimates keep their input's stamp (here 1.7e9 s, not /clock's).
        rig = nh.Rig(peer, NS).wait_matched()
        e = rig.send_one(1e-7)
        assert abs(e["stamp_ns"] * 1e-9 - 1.7e9) < 100, e["stamp_ns"]
        rig.close()

        # The bag loops: /clock back to 1000 s.
        clock.jump(1000.0)
        jumped = time.monotonic()
        got = diags.wait_for(lambda xs: sum(1 for x in xs if x[1] > jumped and x[0] < 2000) >= 3, 30,
                             "three diagnostics after the jump back")
        time.sleep(0.3)
        after = [x for x in diags.snapshot() if x[1] > jumped + 0.2]
        assert after and all(1000.0 <= x[0] <= clock.now_s() + 1 for x in after), \
            f"stamped from the old time line after the jump: {[x[0] for x in after]}"
        # Said once, in the log (the restart itself is checked in the
        # worker's Rust test sim_time_stamps_and_periods_follow_clock).
        assert node.output(400).count("/clock went back from") == 1
    finally:
        clock.stop()

    # The graph: /clock has the one right type, and the node's reader of it.
    types = dict(peer.node.get_topic_names_and_types())
    assert types.get("/clock") == ["rosgraph_msgs/msg/Clock"], types.get("/clock")
    readers = peer.node.get_subscriptions_info_by_topic("/clock")
    assert any(i.node_name == "bfp_force_node" and i.topic_type == "rosgraph_msgs/msg/Clock" for i in readers), \
        [(i.node_name, i.topic_type) for i in readers]
    assert all(i.topic_type == "rosgraph_msgs/msg/Clock" for i in readers)
    assert node.stop(signal.SIGINT, timeout=20) == 0
