"""The node as a managed (lifecycle) node, driven by rclpy's lifecycle_msgs
clients as `ros2 lifecycle set` drives it: with `autostart: false` it starts
unconfigured and the walk configure -> activate -> deactivate -> cleanup ->
shutdown does what the design article says (nothing per sample unless active,
services answered when configured, the recording opened at activate and
finished at deactivate), with rcl_lifecycle's two transition events per
transition; a scene the model refuses fails configure with its reason (on
/diagnostics and in the log) and leaves the node unconfigured; with the
default `autostart: true` the node is active at once."""
import signal
import time

import pytest

import node_harness as nh

DOMAIN = 220
NS = "/lc"
NODE = f"{NS}/bfp_force_node"


def change(peer, transition_id: int = 0, label: str = "") -> bool:
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState

    req = ChangeState.Request(transition=Transition(id=transition_id, label=label))
    return peer.call(ChangeState, f"{NODE}/change_state", req, timeout=30.0).success


def state(peer) -> tuple:
    from lifecycle_msgs.srv import GetState

    s = peer.call(GetState, f"{NODE}/get_state", GetState.Request()).current_state
    return s.id, s.label


def available(peer) -> list:
    from lifecycle_msgs.srv import GetAvailableTransitions

    r = peer.call(GetAvailableTransitions, f"{NODE}/get_available_transitions",
                  GetAvailableTransitions.Request())
    return sorted(d.transition.label for d in r.available_transitions)


def quiet_for(collector, seconds: float, what: str):
    """Nothing new on `collector` for `seconds`."""
    before = len(collector)
    time.sleep(seconds)
    assert len(collector) == before, f"{what}: {len(collector) - before} messages while they should stop"


@pytest.mark.timeout(240)
def test_the_lifecycle_walk(start_node, peer, tmp_path):
    from bfp_interfaces.srv import RecomputeStiffness
    from diagnostic_msgs.msg import DiagnosticArray
    from lifecycle_msgs.msg import State, Transition, TransitionEvent
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from mcap.reader import make_reader

    bag = tmp_path / "lc.mcap"
    params = nh.write_params(tmp_path / "lc.yaml", "bfp_pull", autostart=False, record=str(bag))
    events = peer.collect(TransitionEvent, f"{NODE}/transition_event", qos=nh.reliable_qos(10),
                          keep=lambda m: (m.transition.id, m.start_state.id, m.goal_state.id,
                                          m.transition.label, m.timestamp))
    diags = peer.collect(DiagnosticArray, "/diagnostics", qos=nh.reliable_qos(10),
                         keep=lambda m: [(ord(s.level), s.message, s.hardware_id) for s in m.status])
    rig = nh.Rig(peer, NS)
    node = start_node(params, namespace=NS)
    peer.wait_matched(subscriptions=[events])

    assert state(peer) == (State.PRIMARY_STATE_UNCONFIGURED, "unconfigured")
    assert available(peer) == ["configure", "shutdown"]
    # Unconfigured: no model, so the services say so; samples are not answered.
    r = peer.call(RecomputeStiffness, f"{NS}/recompute_stiffness", RecomputeStiffness.Request(pressure=0.0))
    assert not r.success and "unconfigured" in r.message, r.message
    rig.inst.stream([1e-7] * 50, 500.0)
    quiet_for(rig.estimates, 1.0, "estimates while unconfigured")
    assert not bag.exists()

    # configure: the model is made; inactive answers services, publishes nothing per sample.
    assert change(peer, Transition.TRANSITION_CONFIGURE)
    assert state(peer)[0] == State.PRIMARY_STATE_INACTIVE
    assert available(peer) == ["activate", "cleanup", "shutdown"]
    r = peer.call(RecomputeStiffness, f"{NS}/recompute_stiffness", RecomputeStiffness.Request(pressure=0.0))
    assert r.success and r.k_eq29 > 0, r.message
    rig.inst.stream([1e-7] * 50, 500.0)
    quiet_for(rig.estimates, 1.0, "estimates while inactive")
    assert not bag.exists(), "the recording starts at activate"

    # activate: estimates, and the recording.
    assert change(peer, label="activate")
    assert state(peer)[0] == State.PRIMARY_STATE_ACTIVE
    rig.wait_matched()
    sent = rig.inst.stream([1e-7, 2e-7, 3e-7] * 20, 500.0)
    got = rig.estimates_for(sent)
    assert all(e["valid"] for e in got)
    assert bag.exists()

    # deactivate: the recording is finished (a complete file), outputs stop.
    assert change(peer, Transition.TRANSITION_DEACTIVATE)
    assert state(peer)[0] == State.PRIMARY_STATE_INACTIVE
    with open(bag, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None, "the recording was finished at deactivate"
        topics = {c.topic for c in summary.channels.values()}
        counts = summary.statistics.channel_message_counts
        by_topic = {summary.channels[c].topic: n for c, n in counts.items()}
    assert f"{NS}/force/estimate" in topics
    assert by_topic.get(f"{NS}/piezo/position", 0) >= len(sent)
    assert by_topic.get(f"{NS}/force/estimate", 0) >= len(sent)
    rig.inst.stream([1e-7] * 50, 500.0)
    quiet_for(rig.estimates, 1.0, "estimates after deactivate")

    # cleanup: back to unconfigured, no model.
    assert change(peer, label="cleanup")
    assert state(peer)[0] == State.PRIMARY_STATE_UNCONFIGURED
    r = peer.call(RecomputeStiffness, f"{NS}/recompute_stiffness", RecomputeStiffness.Request(pressure=0.0))
    assert not r.success

    # A scene the model refuses: accepted as a parameter while unconfigured
    # (no model to judge it), then configure fails with the model's reason.
    bad = Parameter(name="area_modulus",
                    value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=1e-12))
    res = peer.call(SetParameters, f"{NODE}/set_parameters", SetParameters.Request(parameters=[bad]))
    assert res.results[0].successful, res.results[0].reason
    diags.clear()
    assert not change(peer, Transition.TRANSITION_CONFIGURE)
    assert state(peer)[0] == State.PRIMARY_STATE_UNCONFIGURED
    got = diags.wait_for(lambda xs: any(lvl == 2 and "area_modulus" in m for st in xs for lvl, m, _ in st),
                         10, "an ERROR naming area_modulus")
    assert any("configure failed" in m for st in got for _, m, _ in st)
    deadline = time.monotonic() + 5
    while "configure failed, the node is unconfigured" not in node.output(400):
        assert time.monotonic() < deadline, f"no log line of the failed configure:\n{node.output(40)}"
        time.sleep(0.05)

    good = Parameter(name="area_modulus",
                     value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=0.0))
    res = peer.call(SetParameters, f"{NODE}/set_parameters", SetParameters.Request(parameters=[good]))
    assert res.results[0].successful
    assert change(peer, label="configure")
    assert change(peer, label="activate")
    # shutdown from active: through deactivate and cleanup to finalized.
    assert change(peer, Transition.TRANSITION_ACTIVE_SHUTDOWN)
    assert state(peer) == (State.PRIMARY_STATE_FINALIZED, "finalized")
    assert available(peer) == []
    assert not change(peer, label="configure"), "nothing leaves finalized"

    # Two transition events per transition (into the transition state, and
    # out of it with the callback's result), in order, as rcl_lifecycle.
    want = [
        (1, 1, 10), (10, 10, 2),     # configure
        (3, 2, 13), (30, 13, 3),     # activate
        (4, 3, 14), (40, 14, 2),     # deactivate
        (2, 2, 11), (20, 11, 1),     # cleanup
        (1, 1, 10), (11, 10, 1),     # configure refused
        (1, 1, 10), (10, 10, 2),     # configure
        (3, 2, 13), (30, 13, 3),     # activate
        (7, 3, 12), (50, 12, 4),     # shutdown
    ]
    got = events.wait_for(lambda xs: len(xs) >= len(want), 10, f"{len(want)} transition events")
    assert [g[:3] for g in got] == want
    assert got[1][3] == "transition_success" and got[9][3] == "transition_failure"
    stamps = [g[4] for g in got]
    assert stamps == sorted(stamps) and abs(stamps[-1] - time.time_ns()) < 60e9
    assert node.stop(signal.SIGINT, timeout=20) == 0
    rig.close()


def test_autostart_is_active_at_once(start_node, peer, tmp_path):
    from lifecycle_msgs.msg import State

    params = nh.write_params(tmp_path / "auto.yaml", "bfp_pull")
    node = start_node(params, namespace=NS)
    assert state(peer) == (State.PRIMARY_STATE_ACTIVE, "active")
    rig = nh.Rig(peer, NS).wait_matched()
    assert rig.send_one(1e-7)["valid"]
    rig.close()
    assert node.stop(signal.SIGINT) == 0


def launch_command(**args) -> list:
    """The node's command line of launch_config/bfp_force.launch.xml with
    `args` over its defaults, as `ros2 launch` substitutes it."""
    import re
    import xml.etree.ElementTree as ET

    path = nh.ROOT / "launch_config" / "bfp_force.launch.xml"
    root = ET.parse(path).getroot()
    values = {a.get("name"): a.get("default") for a in root.iter("arg")}
    values.update({k: str(v) for k, v in args.items()})
    cmd = root.find("executable").get("cmd")
    cmd = re.sub(r"\$\(var (\w+)\)", lambda m: values[m.group(1)], cmd)
    cmd = cmd.replace("$(dirname)", str(path.parent))
    return cmd.split()


def test_the_launch_file_starts_a_managed_node_with_autostart_false(start_node, peer):
    from lifecycle_msgs.msg import State

    argv = launch_command(autostart="false", namespace=NS)
    assert "autostart:=false" in argv
    node = start_node(None, *argv[1:])
    assert state(peer) == (State.PRIMARY_STATE_UNCONFIGURED, "unconfigured")
    assert change(peer, label="configure") and change(peer, label="activate")
    assert state(peer)[0] == State.PRIMARY_STATE_ACTIVE
    assert node.stop(signal.SIGINT) == 0
