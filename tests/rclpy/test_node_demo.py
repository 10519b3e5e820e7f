"""`bfp_force_node --demo`, the README's first command: the node plus a
simulated instrument that publishes over DDS on the node's input topics.
Its estimates reach a plain rclpy subscriber; it prints one status line a
second and no third-party log line, also on a host whose loopback has no
multicast (the Linux default, where RustDDS used to warn ~40 times a
second); `--demo --record` then `bfp analyze --plot` gives a figure; SIGINT
stops both cleanly."""
import math
import re
import shutil
import subprocess
import time

import pytest

import node_harness as nh

DOMAIN = 201

# The example cell at 2.5 cmH2O (README, tests/headline_figures.rs).
F_MAX = 887.54e-12
PUSH_LIMIT = -989.19e-12

# A line of the node's own: its status lines, its ready line, or a tracing
# line of this crate (library or binary).
OWN_LINE = re.compile(r"^(demo: |bfp_force_node: |\S+Z\s+(TRACE|DEBUG|INFO|WARN|ERROR)\s+bfp_force(_node)?(::|:))")
STATUS_LINE = re.compile(
    r"^demo: +(?P<rate>\d+) Hz +force +(?P<force>-?\d+\.\d) pN +contact (?P<rc>\d+\.\d+) um +"
    r"tier (?P<tier>\w+) +bound (?P<bound>\S+) +dp (?P<dp>\d+\.\d+) Pa +latency (?P<lat>\d+\.\d+) ms$")


def third_party(lines):
    return [line for line in lines if line.strip() and not OWN_LINE.match(line)]


def status_lines(lines):
    return [m for m in (STATUS_LINE.match(line) for line in lines) if m]


@pytest.mark.timeout(90)
def test_a_plain_rclpy_subscriber_receives_the_demos_estimates(start_node, peer):
    from bfp_interfaces.msg import ForceEstimate

    node = start_node(None, "--demo")
    got = []
    # rclpy's plainest subscription: default QoS, depth 10.
    sub = peer.node.create_subscription(ForceEstimate, "/force/estimate", got.append, 10)
    try:
        # Up to eight cycles (5 s each) of the demo's piezo: pushes, pulls, rests.
        deadline = time.monotonic() + 40
        while time.monotonic() < deadline:
            forces = [m.force for m in list(got) if m.valid]
            # A subscriber that starts mid-push sees the push and the pull
            # before the first rest: wait for all three.
            pushed = forces and min(forces) < 0.99 * 0.3 * PUSH_LIMIT
            pulled = forces and max(forces) > 0.99 * 0.9 * F_MAX
            if pushed and pulled and any(f == 0.0 for f in forces):
                break
            time.sleep(0.1)
        msgs = list(got)
        assert msgs, f"no estimate received:\n{node.output()}"
        forces = [m.force for m in msgs if m.valid]
        assert len(forces) == len(msgs), [m.message for m in msgs if not m.valid][:3]
        # Pushed to 0.3 of the push limit, pulled to 0.9 of f_max, at rest in between.
        assert min(forces) == pytest.approx(0.3 * PUSH_LIMIT, rel=0.02), min(forces)
        assert max(forces) == pytest.approx(0.9 * F_MAX, rel=0.02), max(forces)
        assert any(f == 0.0 for f in forces), "the rest between cycles gives 0 N"
        assert {m.tier for m in msgs} <= {"linear", "table", "exact"}
        assert all(m.pressure == pytest.approx(nh.PRESSURE, rel=1e-3) for m in msgs)
        assert all(math.isfinite(m.contact_radius) and m.contact_radius > 0 for m in msgs)
        stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in msgs]
        assert abs(stamps[-1] / 1e9 - time.time()) < 5, "stamped with the instrument's (wall) clock"
    finally:
        peer.node.destroy_subscription(sub)
    assert node.stop() == 0
    lines = node.output(tail=10_000).splitlines()
    assert status_lines(lines), "\n".join(lines[-20:])
    assert third_party(lines) == [], "\n".join(third_party(lines))
    assert lines[-1].endswith("bfp_force::ros::node: stopped"), lines[-5:]  # the demo stops at SIGINT


def no_multicast_namespace():
    """A network namespace of its own with lo up and multicast off on it,
    the way lo is on an ordinary Linux host (netns-run.sh turns it on)."""
    if shutil.which("unshare") is None:
        pytest.fail("unshare (util-linux) is needed")
    return ["unshare", "--net", "--", "sh", "-c",
            'ip link set lo up && ip link set lo multicast off && exec "$@"', "sh"]


@pytest.mark.timeout(90)
def test_first_run_shows_live_forces_and_no_third_party_line(start_node, tmp_path):
    """The README's first command as a new user runs it: DDS on localhost,
    no ROS_DISTRO, loopback without multicast; the demo's own subscriber
    prints live forces within seconds and nothing else speaks."""
    started = time.monotonic()
    node = start_node(None, "--demo", prefix=no_multicast_namespace(),
                      env={"ROS_DISTRO": None, "ROS_DOMAIN_ID": None, "FASTDDS_DEFAULT_PROFILES_FILE": None})
    first_force = None
    while time.monotonic() - started < 30:
        forces = [m for m in status_lines(node.output(tail=10_000).splitlines()) if float(m["force"]) != 0.0]
        if forces:
            first_force = time.monotonic() - started
        if len(status_lines(node.output(tail=10_000).splitlines())) >= 8:
            break
        time.sleep(0.1)
    assert node.stop() == 0
    lines = node.output(tail=10_000).splitlines()
    assert first_force is not None and first_force < 10, "\n".join(lines)
    got = status_lines(lines)
    assert len(got) >= 7, "\n".join(lines)
    steady = got[2:]
    assert all(150 <= int(m["rate"]) <= 250 for m in steady), [m["rate"] for m in steady]
    assert all(0 <= float(m["lat"]) < 50 for m in steady)
    assert all(float(m["dp"]) == pytest.approx(nh.PRESSURE, rel=1e-3) for m in steady)
    assert third_party(lines) == [], "\n".join(third_party(lines))
    assert not any("ROS_DISTRO" in line for line in lines)


@pytest.mark.timeout(120)
def test_a_demo_recording_gives_a_first_picture(start_node, binaries, tmp_path):
    bag = tmp_path / "demo.mcap"
    node = start_node(None, "--demo", "--record", str(bag))
    deadline = time.monotonic() + 30
    while len(status_lines(node.output(tail=10_000).splitlines())) < 7 and time.monotonic() < deadline:
        time.sleep(0.2)
    assert node.stop() == 0
    svg = tmp_path / "demo.svg"
    r = subprocess.run([str(binaries["bfp"]), "analyze", str(bag), "--plot", str(svg), "--json"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    import json

    summary = json.loads(r.stdout)
    assert summary["samples"] > 1000 and summary["valid"] == summary["samples"], summary
    assert summary["compared"] == summary["samples"]
    # Live (auto, error_budget 1e-3) against the exact re-analysis: within
    # the budget of the demo's largest force (~0.9 nN), 1 pN.
    assert summary["max_force_difference"] < 1e-12, summary
    assert svg.stat().st_size > 10_000 and svg.read_text().lstrip().startswith("<svg")
