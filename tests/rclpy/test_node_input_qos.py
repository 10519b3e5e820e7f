"""`input_qos`: with `sensor_data` (best effort, keep last 5, rclcpp's
SensorDataQoS) the node hears a driver that publishes with sensor-data QoS
(REP 2003); with `reliable` (the default) such a publisher cannot match, and
/diagnostics says so, and how to fix it, until it goes away. The parameter
is read-only once the node runs."""
import time

import pytest

import fake_instrument as fi
import node_harness as nh

DOMAIN = 203


def best_effort_instrument(peer, ns, start_s):
    from rclpy.qos import qos_profile_sensor_data

    return fi.FakeInstrument(peer.node, namespace=ns, qos=qos_profile_sensor_data,
                             clock=fi.SyntheticClock(int(start_s * 1e9), 1000.0))


@pytest.mark.timeout(120)
def test_a_best_effort_publisher_is_answered_with_sensor_data(start_node, peer, scenes, reference):
    from bfp_interfaces.msg import ForceEstimate

    ns = "/sd"
    start_node(scenes["bfp_pull"], "--ros-args", "-p", "input_qos:=sensor_data", namespace=ns)
    inst = best_effort_instrument(peer, ns, 1.8e9)
    estimates = peer.collect(ForceEstimate, f"{ns}/force/estimate", keep=nh.estimate_record)
    try:
        peer.wait_matched(publishers=[inst.piezo_pub, inst.pressure_pub], subscriptions=[estimates])
        # Best effort: a sample sent before the node's reader has matched
        # the writer is gone; probe until one is answered.
        nh.probe_until_answered(inst, [estimates])
        # The pressure stream is heard too: the model moves to 300 Pa.
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline:
            inst.publish_pressure(300.0)
            stamp = inst.publish_position(0.0)
            time.sleep(0.05)
            e = next((x for x in estimates.snapshot() if x["stamp_ns"] == stamp), None)
            if e and e["pressure"] == 300.0 and e["status"] != nh.NO_PRESSURE_YET:
                break
        else:
            pytest.fail(f"the best-effort pressure was not heard: last {estimates.snapshot()[-3:]}")
        xs = [k * 1e-7 for k in range(10)] * 10  # 0 .. 900 nm, ten times
        stamps = inst.stream(xs, rate=200.0)
        # Loopback drops nothing in practice; best effort promises nothing,
        # so 95 of 100 must come back (and every one that does is right).
        got = estimates.wait_for(lambda items: len({x["stamp_ns"] for x in items} & set(stamps)) >= 95,
                                 20, "95 of 100 estimates")
        by = {x["stamp_ns"]: x for x in got}
        refs = dict(zip(xs[:10], reference.solve_many(scenes["bfp_pull"], xs[:10], pressure=300.0)))
        answered = [(x, by[s]) for x, s in zip(xs, stamps) if s in by]
        problems = nh.compare_with_reference([e for _, e in answered], [x for x, _ in answered],
                                             [refs[x] for x, _ in answered])
        assert problems == [], problems[:5]
    finally:
        for x in (estimates, inst.piezo_pub, inst.pressure_pub):
            peer.destroy(x)


@pytest.mark.timeout(120)
def test_with_reliable_inputs_a_best_effort_publisher_shows_on_diagnostics(start_node, peer, scenes):
    from bfp_interfaces.msg import ForceEstimate
    from diagnostic_msgs.msg import DiagnosticArray
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import DescribeParameters, GetParameters, SetParameters

    ns = "/rel"
    fqn = f"{ns}/bfp_force_node"
    start_node(scenes["bfp_pull"], namespace=ns)
    level = lambda s: int.from_bytes(s.level, "little") if isinstance(s.level, bytes) else s.level  # noqa: E731
    mine = lambda m: [(level(s), s.message) for s in m.status if s.hardware_id == fqn]  # noqa: E731
    diagnostics = peer.collect(DiagnosticArray, "/diagnostics", keep=mine)
    estimates = peer.collect(ForceEstimate, f"{ns}/force/estimate", keep=nh.estimate_record)
    inst = best_effort_instrument(peer, ns, 1.9e9)
    try:
        def mismatch(items):
            return any(lvl >= 1 and "best effort" in msg and "input_qos: sensor_data" in msg
                       for x in items for lvl, msg in x)

        got = diagnostics.wait_for(mismatch, 20, "the QoS mismatch on /diagnostics")
        msg = next(m for x in got for _, m in x if "best effort" in m)
        assert f"{ns}/piezo/position" in msg and f"{ns}/pipette/pressure" in msg, msg
        # Not heard: samples published now get no estimate.
        stamps = inst.stream([1e-7] * 50, rate=100.0)
        time.sleep(1.0)
        assert not set(stamps) & {x["stamp_ns"] for x in estimates.snapshot()}

        # Read-only at run time, as a ROS 2 QoS override is.
        r = peer.call(SetParameters, f"{fqn}/set_parameters", SetParameters.Request(parameters=[Parameter(
            name="input_qos", value=ParameterValue(type=ParameterType.PARAMETER_STRING,
                                                   string_value="sensor_data"))]))
        assert not r.results[0].successful and "read-only" in r.results[0].reason, r.results[0].reason
        r = peer.call(GetParameters, f"{fqn}/get_parameters", GetParameters.Request(names=["input_qos"]))
        assert r.values[0].string_value == "reliable"
        r = peer.call(DescribeParameters, f"{fqn}/describe_parameters",
                      DescribeParameters.Request(names=["input_qos"]))
        assert r.descriptors[0].read_only

        # The publisher goes: so does the warning.
        peer.destroy(inst.piezo_pub)
        peer.destroy(inst.pressure_pub)
        diagnostics.clear()
        diagnostics.wait_for(lambda items: any(x and all("best effort" not in m for _, m in x) for x in items),
                             20, "diagnostics without the QoS mismatch")
    finally:
        for x in (diagnostics, estimates):
            peer.destroy(x)
