"""The `tare` service (std_srvs/srv/Trigger): the latest piezo position
becomes `piezo_zero` through the same path as `ros2 param set piezo_zero`
(visible to get_parameters, announced on /parameter_events); after it the
same position gives 0 N and the paper's Fig. 3 deflection from the new zero
gives 250 pN. Refused with a reason when there is no sample yet, or the
latest one had no usable position. A tare during a recording is in the
recording, and `bfp analyze` follows it."""
import json
import re
import subprocess

import pytest

import node_harness as nh

DOMAIN = 202
NS = "/tare"
FQN = f"{NS}/bfp_force_node"


def tare(peer, ns=NS):
    from std_srvs.srv import Trigger

    return peer.call(Trigger, f"{ns}/tare", Trigger.Request())


def get_param(peer, name):
    from rcl_interfaces.srv import GetParameters

    r = peer.call(GetParameters, f"{FQN}/get_parameters", GetParameters.Request(names=[name]))
    return r.values[0].double_value


@pytest.mark.timeout(120)
def test_tare_refuses_without_a_good_sample_then_sets_the_zero(start_node, peer, scenes, reference):
    from rcl_interfaces.msg import ParameterEvent

    start_node(scenes["bfp_pull"], namespace=NS)
    # No sample yet.
    r = tare(peer)
    assert not r.success and "no piezo sample yet" in r.message, r.message

    events = peer.collect(ParameterEvent, "/parameter_events",
                          keep=lambda m: (m.node, [(p.name, p.value.double_value) for p in m.changed_parameters]))
    rig = nh.Rig(peer, NS).wait_matched()
    try:
        rig.set_pressure(nh.PRESSURE)
        # The latest sample is bad: refused, the zero stays.
        e = rig.garbage("nan-position")
        assert e["status"] == nh.BAD_INPUT
        r = tare(peer)
        assert not r.success and "not finite" in r.message, r.message
        assert get_param(peer, "piezo_zero") == 0.0

        # A good sample at an arbitrary stage position, 1.234 um from the zero.
        p0 = 1.234e-6
        before = rig.send_one(p0)
        assert before["valid"] and before["force"] > 1e-10, before
        r = tare(peer)
        assert r.success, r.message
        m = re.match(r"piezo_zero = (\S+) m ", r.message)
        assert m and float(m[1]) == p0, r.message  # the new zero, all its digits
        assert get_param(peer, "piezo_zero") == p0
        events.wait_for(lambda xs: (FQN, [("piezo_zero", p0)]) in xs, 10, "the piezo_zero parameter event")

        # The same position now gives no force.
        e = rig.send_one(p0)
        assert e["valid"] and e["force"] == 0.0 and e["deflection"] == 0.0, e
        # The paper's Fig. 3 point from the new zero: 250 pN.
        fig3 = reference.solve_force(scenes["bfp_pull"], 2.5e-10)
        e = rig.send_one(p0 + fig3["deflection"])
        assert e["valid"], e
        assert e["force"] == pytest.approx(2.5e-10, rel=max(1e-6, e["error_bound"])), e
        assert abs(e["force"] * 1e12 - 250.0) < 1e-3
    finally:
        rig.close()
        peer.destroy(events)


@pytest.mark.timeout(120)
def test_a_tare_during_a_recording_is_recorded_and_followed_by_bfp_analyze(start_node, peer, scenes, binaries,
                                                                            tmp_path):
    """The tare is in the recording (a /parameter_events message), so the
    offline re-analysis counts from the new zero where the node did."""
    ns = "/tare_rec"
    bag = tmp_path / "tare.mcap"
    node = start_node(scenes["bfp_pull"], "--record", str(bag), namespace=ns)
    rig = nh.Rig(peer, ns).wait_matched()
    try:
        rig.set_pressure(nh.PRESSURE)
        before = rig.send([k * 1e-7 for k in range(10)], rate=200.0)
        assert before[-1]["force"] > 4e-10
        p0 = before[-1]
        r = tare(peer, ns)
        assert r.success, r.message
        after = rig.send([9e-7 + k * 1e-7 for k in range(10)], rate=200.0)
        assert after[0]["force"] == 0.0 and after[-1]["force"] == pytest.approx(p0["force"], rel=1e-6)
    finally:
        rig.close()
    assert node.stop() == 0
    r = subprocess.run([str(binaries["bfp"]), "analyze", str(bag), "--json"], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert summary["parameter_changes"] == 1, summary
    assert summary["compared"] == summary["samples"] == summary["valid"], summary
    assert summary["max_force_difference"] < 1e-15, summary  # live and offline agree across the tare
