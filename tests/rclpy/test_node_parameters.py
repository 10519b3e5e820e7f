"""The node's ROS parameters through the standard rcl_interfaces services, as
`ros2 param` and rclpy use them: every key of the params file is declared,
typed and readable; bad values are refused with a reason and change nothing;
good ones take effect on the estimates; the params-file node-key rules and
`--ros-args -p` overrides at start."""
import math

import pytest

import node_harness as nh

DOMAIN = 174
KEYS = ("contact", "pipette_radius", "cell_radius", "contact_radius", "projection_length",
        "reference_pressure", "pressure", "area_modulus", "adhesion_energy", "series_stiffness", "tier",
        "error_budget", "piezo_joint", "piezo_zero", "piezo_sign", "pressure_offset", "pressure_tolerance",
        "pressure_time_constant", "input_qos", "record",
        # The calibration uncertainty (issue 17): 0 = not given, none in the scene files.
        "pipette_radius_sigma", "cell_radius_sigma", "contact_radius_sigma", "projection_length_sigma",
        "pressure_sigma", "area_modulus_sigma", "adhesion_energy_sigma", "series_stiffness_sigma",
        "piezo_zero_sigma", "length_scale_sigma")
STRINGS = {"contact", "tier", "piezo_joint", "input_qos", "record"}


def pvalue(v):
    """A Python value as rcl_interfaces/msg/ParameterValue."""
    from rcl_interfaces.msg import ParameterType, ParameterValue

    if isinstance(v, bool):
        return ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=v)
    if isinstance(v, int):
        return ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=v)
    if isinstance(v, float):
        return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=v)
    return ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=v)


def plain(pv):
    from rcl_interfaces.msg import ParameterType as T

    return {T.PARAMETER_NOT_SET: None, T.PARAMETER_BOOL: pv.bool_value, T.PARAMETER_INTEGER: pv.integer_value,
            T.PARAMETER_DOUBLE: pv.double_value, T.PARAMETER_STRING: pv.string_value}.get(pv.type, ("?", pv.type))


class Params:
    def __init__(self, peer, fqn):
        self.peer, self.fqn = peer, fqn

    def list(self):
        from rcl_interfaces.srv import ListParameters

        return list(self.peer.call(ListParameters, f"{self.fqn}/list_parameters", ListParameters.Request()).result.names)

    def get(self, *names):
        from rcl_interfaces.srv import GetParameters

        r = self.peer.call(GetParameters, f"{self.fqn}/get_parameters", GetParameters.Request(names=list(names)))
        assert len(r.values) == len(names)
        return {n: plain(v) for n, v in zip(names, r.values)}

    def types(self, *names):
        from rcl_interfaces.srv import DescribeParameters

        r = self.peer.call(DescribeParameters, f"{self.fqn}/describe_parameters",
                           DescribeParameters.Request(names=list(names)))
        return {d.name: d.type for d in r.descriptors}

    def set(self, **values):
        from rcl_interfaces.msg import Parameter
        from rcl_interfaces.srv import SetParameters

        req = SetParameters.Request(parameters=[Parameter(name=k, value=pvalue(v)) for k, v in values.items()])
        r = self.peer.call(SetParameters, f"{self.fqn}/set_parameters", req)
        assert len(r.results) == len(values)
        return [(x.successful, x.reason) for x in r.results]


@pytest.fixture(scope="module")
def pull_node(module_starter, peer, scenes):
    ns = "/par"
    node = module_starter.node(scenes["bfp_pull"], namespace=ns)
    rig = nh.Rig(peer, ns).wait_matched()
    rig.set_pressure(nh.PRESSURE)
    yield node, Params(peer, f"{ns}/bfp_force_node"), rig
    rig.close()


@pytest.mark.timeout(60)
def test_every_params_file_key_is_declared_with_its_value_and_type(pull_node):
    from rcl_interfaces.msg import ParameterType as T

    _, params, _ = pull_node
    names = params.list()
    missing = [k for k in KEYS if k not in names]
    assert missing == [], f"not declared: {missing}; declared: {names}"
    scene = nh.scene_params("bfp_pull")
    got = params.get(*KEYS)
    for k in KEYS:
        want = scene.get(k, 0.0 if k.endswith("_sigma") else "")
        if k in STRINGS:
            assert got[k] == (want if want is not None else ""), k
        else:
            assert isinstance(got[k], float) and got[k] == pytest.approx(float(want), rel=1e-15), (k, got[k])
    types = params.types(*KEYS)
    assert all(types[k] == (T.PARAMETER_STRING if k in STRINGS else T.PARAMETER_DOUBLE) for k in KEYS), types


@pytest.mark.timeout(60)
@pytest.mark.parametrize("name,value,why", [
    ("pipette_radius", 4.0e-6, "pipette_radius"),     # >= cell_radius
    ("tier", "fast", "tier"),                         # no such tier
    ("pressure", -5.0, "pressure"),                   # suction must be > 0
    ("piezo_sign", 0.5, "piezo_sign"),                # +1 or -1
    ("contact", "glued", "contact"),                  # fixed | free
    ("cell_radius", math.nan, "cell_radius"),
    ("pipette_radius", "big", ""),                    # wrong type
    ("pipette_radius_sigma", -1.0e-7, "pipette_radius_sigma"),  # a sigma is >= 0
    ("area_modulus_sigma", 0.05, "area_modulus"),     # no K_A in the scene: no sigma of it
])
def test_a_bad_value_is_refused_with_a_reason_and_changes_nothing(pull_node, name, value, why):
    node, params, rig = pull_node
    before = params.get(*KEYS)
    f_before = rig.send_one(1.0e-7)["force"]
    ((ok, reason),) = params.set(**{name: value})
    assert not ok, f"{name} = {value!r} was accepted"
    assert reason.strip(), "the refusal gives a reason"
    if why:
        assert why in reason, reason
    after = params.get(*KEYS)
    assert after == before, {k: (before[k], after[k]) for k in KEYS if before[k] != after[k]}
    assert rig.send_one(1.0e-7)["force"] == f_before
    assert node.alive()


@pytest.mark.timeout(60)
def test_a_good_value_takes_effect_on_the_estimates(pull_node, reference, tmp_path, scenes):
    node, params, rig = pull_node
    pull = scenes["bfp_pull"]
    e = rig.send_one(1.0e-7)
    ref = reference.solve(pull, 1.0e-7)
    assert e["force"] == pytest.approx(ref["force"], rel=max(1e-6, e["error_bound"]))
    try:
        ((ok, reason),) = params.set(piezo_sign=-1.0)
        assert ok, reason
        assert params.get("piezo_sign") == {"piezo_sign": -1.0}
        e = rig.send_one(1.0e-7)
        ref = reference.solve(pull, -1.0e-7)
        assert e["force"] < 0
        assert e["force"] == pytest.approx(ref["force"], rel=max(1e-6, e["error_bound"]))
        # A geometry change rebuilds the model: compare with the same scene
        # offline.
        ((ok, reason),) = params.set(contact_radius=0.5e-6)
        assert ok, reason
        e = rig.send_one(1.0e-7)
        other = nh.write_params(tmp_path / "rc.yaml", "bfp_pull", contact_radius=0.5e-6)
        ref = reference.solve(other, -1.0e-7)
        assert e["contact_radius"] == pytest.approx(0.5e-6, rel=1e-12)
        assert e["force"] == pytest.approx(ref["force"], rel=max(1e-6, e["error_bound"]))
        # A sigma: the estimates carry a calibration uncertainty from now on.
        assert math.isnan(e["force_uncertainty"])
        ((ok, reason),) = params.set(pipette_radius_sigma=1.0e-7)
        assert ok, reason
        e = rig.send_one(1.0e-7)
        assert math.isfinite(e["force_uncertainty"]) and e["force_uncertainty"] > 0, e
        # Several at once (the tier): reported per parameter.
        res = params.set(tier="exact", error_budget=1e-4)
        assert all(ok for ok, _ in res), res
        e = rig.send_one(1.0e-7)
        assert e["tier"] == "exact"
    finally:
        params.set(piezo_sign=1.0, contact_radius=0.75e-6, tier="auto", error_budget=1e-3,
                   pipette_radius_sigma=0.0)
    assert params.get("piezo_sign", "contact_radius", "tier") == {
        "piezo_sign": 1.0, "contact_radius": 0.75e-6, "tier": "auto"}
    assert node.alive()


@pytest.mark.timeout(60)
def test_node_key_rules_and_command_line_overrides(start_node, peer, tmp_path):
    """`/**` applies to every node, the fully qualified name wins over it,
    and `--ros-args -p` wins over the file."""
    f = tmp_path / "keys.yaml"
    f.write_text(
        "/**:\n  ros__parameters:\n    tier: table\n    error_budget: 5.0e-3\n    piezo_zero: 1.0e-6\n"
        "/keys/bfp_force_node:\n  ros__parameters:\n    tier: exact\n"
        "/elsewhere/bfp_force_node:\n  ros__parameters:\n    piezo_zero: 9.0\n"
    )
    start_node(None, "--ros-args", "--params-file", str(f), "-r", "__ns:=/keys", "-p", "pressure_tolerance:=0.01")
    p = Params(peer, "/keys/bfp_force_node")
    got = p.get("tier", "error_budget", "piezo_zero", "pressure_tolerance", "cell_radius")
    assert got == {"tier": "exact", "error_budget": 5.0e-3, "piezo_zero": 1.0e-6, "pressure_tolerance": 0.01,
                   "cell_radius": 3.0e-6}  # the rest: the built-in default cell


@pytest.mark.timeout(30)
def test_a_bad_params_file_is_refused_at_start_with_a_reason(binaries, domain, tmp_path):
    f = nh.write_params(tmp_path / "bad.yaml", "bfp_pull", pipette_radius=3.5e-6)
    n = nh.NodeProcess(["--params-file", str(f)], domain, binary=binaries["node"])
    try:
        rc = n.wait(20)
    finally:
        n.kill()
    assert rc != 0
    assert "pipette_radius" in n.output(), n.output()
    assert nh.READY_LINE not in n.output()


@pytest.mark.timeout(60)
def test_the_launch_files_wildcard_key_applies_in_every_namespace(start_node, peer):
    """launch_config/*.yaml use the key `/**`: by the ROS 2 rules it selects
    every node that reads the file, in the root namespace and in /other
    alike (a bare `bfp_force_node:` key would silently skip /other)."""
    start_node(nh.SCENES / "push_cantilever.yaml")
    start_node(nh.SCENES / "push_cantilever.yaml", namespace="/other")
    want = {"contact": "free", "piezo_sign": -1.0, "series_stiffness": 7.1e-3, "area_modulus": 0.5}
    root = Params(peer, "/bfp_force_node").get("contact", "piezo_sign", "series_stiffness", "area_modulus")
    assert root == want
    other = Params(peer, "/other/bfp_force_node").get("contact", "piezo_sign", "series_stiffness", "area_modulus")
    assert other == want


@pytest.mark.timeout(60)
def test_described_parameters_show_their_ranges_and_a_value_outside_is_refused_with_it(pull_node):
    """What `ros2 param describe` and rqt show: a description for every key,
    the range the scene rules give (strict bounds as the smallest positive
    double), read_only where it is; a value outside its range is refused
    with that range in the reason."""
    from rcl_interfaces.srv import DescribeParameters

    node, params, _ = pull_node
    names = params.list()
    r = params.peer.call(DescribeParameters, f"{params.fqn}/describe_parameters",
                         DescribeParameters.Request(names=names))
    d = {x.name: x for x in r.descriptors}
    assert all(x.description.strip() for x in d.values()), [n for n, x in d.items() if not x.description.strip()]
    fp = {n: (x.floating_point_range[0].from_value, x.floating_point_range[0].to_value,
              x.floating_point_range[0].step) for n, x in d.items() if x.floating_point_range}
    assert 0.0 < fp["cell_radius"][0] < 1e-300 and fp["cell_radius"][1] > 1e300
    assert fp["contact_radius"][0] == 0.0 and fp["area_modulus"][0] == 0.0
    assert fp["piezo_sign"] == (-1.0, 1.0, 2.0)
    assert fp["event_separation"][1] == 3600.0 and fp["event_min_bond"] == (0.0, 3600.0, 0.0)
    assert all(n in fp for n in names if n.endswith("_sigma"))
    assert "tier" not in fp and "linear" in d["tier"].additional_constraints
    assert d["autostart"].read_only and d["input_qos"].read_only and not d["pressure"].read_only
    assert not any(x.integer_range for x in d.values())
    # Every double parameter has its range.
    doubles = {n for n, x in d.items() if x.type == 3}
    assert doubles - set(fp) == set(), f"doubles without a range: {doubles - set(fp)}"
    for name, value, shown in [("pressure", -5.0, "[0 (excluded), inf]"),
                               ("event_separation", 5000.0, "[0 (excluded), 3600]"),
                               ("piezo_sign", 0.0, "[-1, 1] in steps of 2"),
                               ("area_modulus", -1.0, "[0, inf]")]:
        ((ok, reason),) = params.set(**{name: value})
        assert not ok and "outside its range" in reason and shown in reason, (name, reason)
    assert node.alive()
