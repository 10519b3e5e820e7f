"""`bfp play --clock` of a recorded `--demo` session into a fresh node under
sim time gives back the recorded estimates: every recorded piezo sample is
answered again, with its own stamp; where both runs used the same suction
(the demo's pressure is a second stream with a little noise, and which of
its messages a sample meets depends on how the two streams interleave on
arrival) the force agrees within the two estimates' bounds; and the new
node's own stamps (diagnostics) are on the recording's time, not today's."""
import signal
import subprocess
import time

import pytest

import node_harness as nh

DOMAIN = 223


def recorded_estimates(path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, message, m in reader.iter_decoded_messages(topics=["/force/estimate"]):
            out[m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec] = {
                "force": m.force, "error_bound": m.error_bound, "pressure": m.pressure, "valid": m.valid,
                "log_time": message.log_time,
            }
    return out


@pytest.mark.timeout(240)
def test_a_replayed_session_gives_back_its_estimates(start_node, peer, binaries, tmp_path):
    from bfp_interfaces.msg import ForceEstimate
    from diagnostic_msgs.msg import DiagnosticArray

    bag = tmp_path / "session.mcap"
    rec = start_node(None, "--demo", "--record", str(bag))
    time.sleep(4.0)
    assert rec.stop(signal.SIGINT, timeout=30) == 0
    want = recorded_estimates(bag)
    assert len(want) > 400, len(want)
    t_first = min(w["log_time"] for w in want.values()) * 1e-9

    got = peer.collect(ForceEstimate, "/force/estimate", keep=nh.estimate_record)
    diags = peer.collect(DiagnosticArray, "/diagnostics", qos=nh.reliable_qos(10),
                         keep=lambda m: m.header.stamp.sec + m.header.stamp.nanosec * 1e-9)
    params = tmp_path / "sim.yaml"
    params.write_text("/**:\n  ros__parameters:\n    use_sim_time: true\n")
    node = start_node(params)
    peer.wait_matched(subscriptions=[got])
    env = dict(__import__("os").environ, ROS_DOMAIN_ID=str(DOMAIN), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    p = subprocess.run([str(binaries["bfp"]), "play", str(bag), "--clock", "100",
                        "--topics", "/piezo/position", "/pipette/pressure",
                        "--wait-for-subscribers", "1", "--delay", "1"],
                       capture_output=True, text=True, env=env, timeout=120)
    assert p.returncode == 0, p.stderr
    items = got.wait_for(lambda xs: set(want) <= {e["stamp_ns"] for e in xs}, 30,
                         "an estimate for every recorded sample")
    by = {e["stamp_ns"]: e for e in items}
    same_pressure = 0
    for stamp, w in want.items():
        e = by[stamp]
        assert e["valid"] == w["valid"], (stamp, e, w)
        if e["pressure"] == w["pressure"] and w["valid"]:
            same_pressure += 1
            bound = e["error_bound"] + w["error_bound"]
            assert abs(e["force"] - w["force"]) <= bound, (stamp, e["force"], w["force"], bound)
    assert same_pressure >= 0.5 * len(want), f"{same_pressure} of {len(want)} at the recorded suction"
    # The new node's own stamps are on the recording's time line.
    stamps = [d for d in diags.snapshot() if d > 0]
    assert stamps and all(abs(d - t_first) < 60 for d in stamps), (t_first, stamps[:5])
    assert node.stop(signal.SIGINT, timeout=20) == 0
