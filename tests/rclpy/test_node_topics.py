"""bfp_force_node's per-sample outputs against the offline reference: for
the same piezo displacements, force/estimate must carry what `bfp solve`
computes (force, contact radius, the cell's own deflection; relative 1e-6 or
the estimate's own error_bound, whichever is larger), with the input's header
stamp, and force/wrench must mirror every valid estimate. The pull scene
(fixed contact, both signs, past the force maximum and beyond any solution)
and the cantilever push scene (free contact, K_A, series stiffness,
piezo_sign -1); pressure changes; joint selection and the piezo mapping;
remapping; the ROS graph as rclpy sees it."""
import math

import pytest

import node_harness as nh

DOMAIN = 172


def linspace(a, b, n):
    return [a + (b - a) * i / (n - 1) for i in range(n)]


def check_wrenches(rig, estimates):
    """force/wrench: one per valid estimate, same stamp and frame, force.z
    equal to ForceEstimate.force, nothing else set; none for invalid ones."""
    valid = [e for e in estimates if e["valid"]]
    stamps = {e["stamp_ns"] for e in estimates}
    # The wrench of the last valid estimate is published before or with it:
    # give the subscription a moment to catch up by waiting on the count.
    rig.wrenches.wait_for(lambda ws: len({w["stamp_ns"] for w in ws} & stamps) >= len(valid), 10,
                          f"{len(valid)} wrenches")
    by = {}
    for w in rig.wrenches.snapshot():
        if w["stamp_ns"] in stamps:
            by.setdefault(w["stamp_ns"], []).append(w)
    assert all(len(v) == 1 for v in by.values()), "a sample got more than one wrench"
    for e in estimates:
        if not e["valid"]:
            assert e["stamp_ns"] not in by, f"invalid estimate (status {e['status']}) has a wrench"
            continue
        w = by[e["stamp_ns"]][0]
        assert w["force"] == (0.0, 0.0, e["force"])
        assert w["torque"] == (0.0, 0.0, 0.0)
        assert w["frame_id"] == e["frame_id"]


@pytest.fixture
def rig_factory(peer):
    rigs = []

    def make(namespace, **kw):
        r = nh.Rig(peer, namespace, **kw)
        rigs.append(r)
        return r

    yield make
    for r in rigs:
        r.close()


def run_scene(module_starter, peer, reference, params, ns, positions, xs):
    """Start a node on params in ns, stream positions, return what came back
    with the bfp solve reference of each displacement xs."""
    node = module_starter.node(params, namespace=ns)
    rig = nh.Rig(peer, ns).wait_matched()
    rig.set_pressure(nh.PRESSURE)
    estimates = rig.send(positions, rate=200)
    refs = reference.solve_many(params, xs)
    return {"node": node, "rig": rig, "estimates": estimates, "refs": refs, "xs": xs}


@pytest.fixture(scope="module")
def pull(module_starter, peer, reference, scenes):
    # Both signs (a flat-tipped rod pushes, a glued bead pulls), up to and
    # past the force maximum (~2.9 um) and beyond any solution (3.18 um).
    xs = linspace(-3.0e-7, 2.8e-6, 32) + [0.0, 3.0e-6, 3.1e-6, 3.5e-6, 5.0e-6]
    run = run_scene(module_starter, peer, reference, scenes["bfp_pull"], "/topics_pull", xs, xs)
    yield run
    run["rig"].close()


@pytest.fixture(scope="module")
def push(module_starter, peer, reference, scenes):
    p = nh.scene_params("push_cantilever")
    assert p["piezo_sign"] == -1.0 and p["series_stiffness"] == 7.1e-3
    # piezo_sign -1: a positive piezo position is a push (negative X); past
    # the push limit (Rc reaches Rp at X = -1.345 um) and a pull (no adhesion:
    # impossible) at the end.
    positions = linspace(0.0, 1.3e-6, 27) + [1.4e-6, 2.0e-6, -1.0e-7]
    run = run_scene(module_starter, peer, reference, scenes["push_cantilever"], "/topics_push", positions,
                    [-x for x in positions])
    yield run
    run["rig"].close()


@pytest.mark.timeout(90)
def test_pull_scene_forces_match_bfp_solve(pull):
    problems = nh.compare_with_reference(pull["estimates"], pull["xs"], pull["refs"], contact=False)
    assert problems == [], "\n".join(problems)
    estimates = pull["estimates"]
    for e in estimates:
        assert e["pressure"] == nh.PRESSURE
        if e["valid"]:
            assert e["status"] in (nh.OK, nh.TIER_FALLBACK, nh.PAST_FORCE_MAXIMUM), e
            assert e["tier"] in ("linear", "table", "exact"), e  # never "auto"
            assert math.isfinite(e["error_bound"]) and e["error_bound"] >= 0, e
            assert e["contact_radius"] == pytest.approx(7.5e-7, rel=1e-12)  # fixed contact
            # Past the force maximum df/dD < 0: that is what the maximum is.
            assert (e["stiffness"] > 0) == (e["status"] != nh.PAST_FORCE_MAXIMUM), e
            assert e["tension"] > 0 and e["curvature_radius"] > 0 and e["projection_length"] > 0
        else:
            assert e["status"] in (nh.NO_SOLUTION, nh.PAST_FORCE_MAXIMUM), e
            assert e["message"], "an invalid estimate says why"
            assert math.isnan(e["force"]) or not e["valid"]
    assert sum(e["valid"] for e in estimates) >= 33
    assert not estimates[-1]["valid"]  # 5 um: no shape exists
    # A pull lengthens the cell: force positive for dD > 0, negative for dD < 0.
    assert estimates[0]["force"] < 0 < estimates[31]["force"]
    assert pull["node"].alive()


@pytest.mark.timeout(60)
def test_pull_scene_mirrors_stamps_and_wrenches(pull):
    sent = dict(pull["rig"].inst.published.piezo)
    for e in pull["estimates"]:
        assert e["stamp_ns"] in sent  # the input's stamp, mirrored
        assert e["frame_id"] == "piezo"
    check_wrenches(pull["rig"], pull["estimates"])


@pytest.mark.timeout(60)
def test_cantilever_push_scene_forces_and_deflections_match_bfp_solve(push):
    estimates, xs = push["estimates"], push["xs"]
    problems = nh.compare_with_reference(estimates, xs, push["refs"], series_stiffness=7.1e-3, contact=False)
    assert problems == [], "\n".join(problems)
    valid = [e for e in estimates if e["valid"]]
    assert len(valid) >= 26
    for e, x in zip(estimates, xs):
        if e["valid"] and x < 0:
            assert e["force"] < 0  # pushing
            # X = dD + f/k: the cell's part and the cantilever's add up.
            assert e["deflection"] + e["force"] / 7.1e-3 == pytest.approx(x, rel=1e-6, abs=1e-15)
            assert 0 < e["contact_radius"] < 1.25e-6  # free contact, below Rp
    # Past the push limit (Rc reaches Rp) and pulling (no adhesion): invalid.
    assert [e["valid"] for e in estimates[-3:]] == [False, False, False]
    radii = [e["contact_radius"] for e in valid[1:]]
    assert all(b > a for a, b in zip(radii, radii[1:])), "contact grows as the push deepens"
    check_wrenches(push["rig"], estimates)


@pytest.mark.timeout(60)
@pytest.mark.parametrize("scene", ["pull", "push"])
def test_contact_radius_matches_bfp_solve_within_the_estimates_accuracy(request, scene):
    """Relative 1e-6 or the estimate's error_bound, like the force: a
    contact radius less accurate than the force bound it is published with
    would be a silent loss of accuracy."""
    run = request.getfixturevalue(scene)
    problems = [p for p in nh.compare_with_reference(run["estimates"], run["xs"], run["refs"],
                                                     series_stiffness=7.1e-3 if scene == "push" else 0.0)
                if "contact_radius" in p]
    assert problems == [], "\n".join(problems)


@pytest.mark.timeout(60)
@pytest.mark.parametrize("scene", ["pull", "push"])
def test_error_bound_is_a_relative_bound_that_holds(request, scene):
    """ForceEstimate.msg: error_bound is the bound on the relative force
    error (dimensionless); under `auto` an OK estimate meets error_budget."""
    run = request.getfixturevalue(scene)
    problems = nh.error_bound_problems(run["estimates"], run["refs"])
    assert problems == [], "\n".join(problems[:10])
    for e in run["estimates"]:
        # auto met the budget (else TIER_FALLBACK); relative: undefined at f = 0
        if e["valid"] and e["status"] == nh.OK and abs(e["force"]) > 1e-18:
            assert e["error_bound"] <= 1e-3, e


@pytest.mark.timeout(90)
def test_pull_scene_follows_the_measured_pressure(start_node, rig_factory, reference, scenes):
    params = scenes["bfp_pull"]
    start_node(params, namespace="/topics_dp")
    rig = rig_factory("/topics_dp").wait_matched()
    xs = linspace(-2e-7, 1.5e-6, 12)
    for dp in (nh.PRESSURE, 400.0, 150.0):
        rig.set_pressure(dp)
        estimates = rig.send(xs, rate=200)
        assert {e["pressure"] for e in estimates} == {dp}
        refs = reference.solve_many(params, xs, pressure=dp)
        problems = nh.compare_with_reference(estimates, xs, refs)
        assert problems == [], f"dp = {dp}:\n" + "\n".join(problems)
    assert all(e["status"] in (nh.OK, nh.TIER_FALLBACK) for e in estimates)


@pytest.mark.timeout(60)
def test_joint_selection_zero_sign_and_pressure_offset_map_the_inputs(
        start_node, rig_factory, reference, tmp_path, scenes):
    params = nh.write_params(tmp_path / "stage.yaml", "bfp_pull", piezo_joint="stage_z",
                             piezo_zero=2.0e-6, piezo_sign=-1.0, pressure_offset=101325.0)
    start_node(params, namespace="/topics_joint")
    rig = rig_factory("/topics_joint", joint="stage_z", extra_joints=["stage_x", "stage_y"],
                      extra_first=True).wait_matched()
    # An absolute sensor: the suction is fluid_pressure - pressure_offset.
    rig.set_pressure(101325.0 + 300.0, expect=300.0, probe=2.0e-6)
    positions = [2.0e-6, 1.9e-6, 1.5e-6, 2.2e-6]
    xs = [-(x - 2.0e-6) for x in positions]  # displacement = sign * (position - zero)
    estimates = rig.send(positions, rate=100)
    for e in estimates:
        assert e["pressure"] == pytest.approx(300.0, rel=1e-9)
    refs = reference.solve_many(scenes["bfp_pull"], xs, pressure=estimates[0]["pressure"])
    assert nh.compare_with_reference(estimates, xs, refs) == []
    assert estimates[0]["force"] == pytest.approx(0.0, abs=1e-18)
    assert estimates[1]["force"] > 0 and estimates[3]["force"] < 0


@pytest.mark.timeout(60)
def test_remapped_name_namespace_and_topic(start_node, peer, reference, scenes):
    import fake_instrument as fi

    start_node(scenes["bfp_pull"], "--ros-args", "-r", "__ns:=/rig7", "-r", "__node:=probe",
               "-r", "piezo/position:=stage/z")
    peer.wait_graph(lambda: ("probe", "/rig7") in peer.node.get_node_names_and_namespaces(), 15,
                    "node /rig7/probe")
    from bfp_interfaces.msg import ForceEstimate
    from sensor_msgs.msg import JointState

    est = peer.collect(ForceEstimate, "/rig7/force/estimate", keep=nh.estimate_record)
    pub = peer.publisher(JointState, "/rig7/stage/z")
    peer.wait_matched(publishers=[pub], subscriptions=[est])
    inst = fi.FakeInstrument(peer.node, namespace="/rig7")
    m = inst.position_msg(1.0e-7, 1_234_000_000_000)
    pub.publish(m)
    (e,) = est.wait_count(1, 10)
    assert e["stamp_ns"] == 1_234_000_000_000
    r = reference.solve(scenes["bfp_pull"], 1.0e-7)
    assert e["force"] == pytest.approx(r["force"], rel=max(1e-6, e["error_bound"]))
    subs = dict(peer.node.get_subscriber_names_and_types_by_node("probe", "/rig7"))
    assert "/rig7/stage/z" in subs and "/rig7/piezo/position" not in subs
    peer.destroy(est)
    peer.destroy(pub)


@pytest.mark.timeout(60)
def test_graph_shows_the_node_its_topics_and_service_with_ros_type_names(start_node, peer, scenes):
    start_node(scenes["bfp_pull"], namespace="/topics_graph")
    name, ns = "bfp_force_node", "/topics_graph"
    peer.wait_graph(lambda: (name, ns) in peer.node.get_node_names_and_namespaces(), 15,
                    f"node {ns}/{name}")
    want_pubs = {
        f"{ns}/force/estimate": "bfp_interfaces/msg/ForceEstimate",
        f"{ns}/force/wrench": "geometry_msgs/msg/WrenchStamped",
        f"{ns}/stiffness": "bfp_interfaces/msg/Stiffness",
        "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
    }
    want_subs = {
        f"{ns}/piezo/position": "sensor_msgs/msg/JointState",
        f"{ns}/pipette/pressure": "sensor_msgs/msg/FluidPressure",
    }
    want_srv = {f"{ns}/recompute_stiffness": "bfp_interfaces/srv/RecomputeStiffness"}

    def have(got, want):
        return all(t in got and want[t] in got[t] for t in want)

    def graph():
        pubs = dict(peer.node.get_publisher_names_and_types_by_node(name, ns))
        subs = dict(peer.node.get_subscriber_names_and_types_by_node(name, ns))
        srvs = dict(peer.node.get_service_names_and_types_by_node(name, ns))
        return pubs, subs, srvs

    try:
        peer.wait_graph(lambda: all(have(g, w) for g, w in zip(graph(), (want_pubs, want_subs, want_srv))),
                        15, "every topic and service of the node")
    except nh.HarnessError as e:
        raise AssertionError(f"{e}; graph: {graph()}")
    pubs, subs, srvs = graph()
    for t, ty in {**want_pubs, **want_subs}.items():
        assert pubs.get(t, subs.get(t)) == [ty], (t, pubs.get(t, subs.get(t)))
    # Parameter services of a ROS node, under its name.
    for s in ("list_parameters", "get_parameters", "set_parameters", "describe_parameters"):
        assert f"{ns}/{name}/{s}" in srvs, sorted(srvs)
    # The whole-graph view agrees (types by topic).
    topics = dict(peer.node.get_topic_names_and_types())
    for t, ty in {**want_pubs, **want_subs}.items():
        assert ty in topics[t]
