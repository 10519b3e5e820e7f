"""recompute_stiffness and the stiffness topic: the service's calibration
against `bfp stiffness` at the latest measured and at requested pressures
(k_eq29 proportional to dp at constant area, not with K_A), the stiffness
topic at start (transient local: a subscriber that comes late still gets
it), republished when dp moves beyond pressure_tolerance and when the service
is called, and not when dp stays within it."""
import math
import time

import bfp_force
import pytest

import node_harness as nh

DOMAIN = 173
FIELDS = ("pressure", "k_eq29", "k_eq30", "k_evans", "tension", "cell_radius", "projection_length",
          "linear_range", "force_maximum")


def bfp_stiffness(params, pressure=None):
    """`bfp stiffness --params FILE [--pressure P] --json`, from `bfp_force`."""
    d = bfp_force.Scene.from_params_file(str(params)).stiffness(pressure=pressure)
    d.setdefault("force_maximum", math.nan)  # a scene without one: NaN on the wire
    return d


def assert_calibration(got: dict, want: dict, what: str):
    for k in FIELDS:
        g, w = got[k], want[k]
        if isinstance(w, float) and math.isnan(w):
            assert math.isnan(g), f"{what}: {k} = {g!r}, expected NaN (the scene has none)"
        else:
            assert g == pytest.approx(w, rel=1e-6, abs=1e-30), f"{what}: {k} = {g!r}, bfp stiffness {w!r}"


def call(peer, ns, pressure, timeout=15.0):
    from bfp_interfaces.srv import RecomputeStiffness

    r = peer.call(RecomputeStiffness, f"{ns}/recompute_stiffness",
                  RecomputeStiffness.Request(pressure=pressure), timeout)
    d = {k: getattr(r, k) for k in FIELDS}
    d["success"], d["message"] = r.success, r.message
    return d


def stiffness_collector(peer, ns):
    from bfp_interfaces.msg import Stiffness

    return peer.collect(Stiffness, f"{ns}/stiffness", qos=nh.reliable_qos(10, transient_local=True),
                        keep=nh.stiffness_record)


@pytest.mark.timeout(90)
def test_service_and_topic_on_the_pull_scene(start_node, peer, scenes):
    import fake_instrument as fi

    params = scenes["bfp_pull"]
    ns = "/svc_pull"
    start_node(params, namespace=ns)
    base = bfp_stiffness(params)

    # Late subscriber: the node published its calibration at start, before
    # this subscription existed; transient local hands it over anyway.
    time.sleep(1.0)  # deliberately late
    topic = stiffness_collector(peer, ns)
    (first,) = topic.wait_count(1, 15)[:1]
    assert_calibration(first, base, "stiffness at start")

    # No pressure measured yet: "latest" is the configured one. Every call
    # also republishes the topic.
    n = len(topic)
    r = call(peer, ns, 0.0)
    assert r["success"], r["message"]
    assert_calibration(r, base, "service, pressure 0")
    assert_calibration(topic.wait_count(n + 1, 10)[-1], base, "topic after the service call")
    r_nan = call(peer, ns, math.nan)
    assert r_nan["success"] and r_nan["pressure"] == base["pressure"]

    # A requested pressure: constant area, the shape depends on f/dp only,
    # so every stiffness scales with dp and the geometry stays.
    n = len(topic)
    r2 = call(peer, ns, 2 * nh.PRESSURE)
    assert r2["success"], r2["message"]
    assert_calibration(r2, bfp_stiffness(params, 2 * nh.PRESSURE), "service, 2 dp")
    for k in ("k_eq29", "k_eq30", "k_evans", "tension", "force_maximum"):
        assert r2[k] == pytest.approx(2 * r[k], rel=1e-6), k
    for k in ("cell_radius", "projection_length", "linear_range"):
        assert r2[k] == pytest.approx(r[k], rel=1e-6), k
    topic.wait_count(n + 1, 10)

    # A measured pressure beyond the tolerance: a new calibration on the
    # topic, and "latest" follows it.
    inst = fi.FakeInstrument(peer.node, namespace=ns)
    assert inst.wait_for_subscribers(timeout=15)
    n = len(topic)
    inst.publish_pressure(300.0)
    items = topic.wait_count(n + 1, 10)
    assert_calibration(items[-1], bfp_stiffness(params, 300.0), "topic after dp = 300")
    r3 = call(peer, ns, 0.0)
    assert r3["success"] and r3["pressure"] == 300.0
    assert r3["k_eq29"] == pytest.approx(r["k_eq29"] * 300.0 / nh.PRESSURE, rel=1e-6)

    # Within pressure_tolerance (1e-3 relative): nothing republished.
    n = len(topic)
    inst.publish_pressure(300.0 * (1 + 2e-4))
    inst.publish_pressure(300.0 * (1 - 2e-4))
    time.sleep(1.0)  # proving an absence: nothing may arrive in this second
    assert len(topic) == n, topic.snapshot()[n:]
    # ... and beyond it, at once.
    inst.publish_pressure(300.0 * (1 + 5e-3))
    items = topic.wait_count(n + 1, 10)
    assert items[-1]["pressure"] == pytest.approx(300.0 * (1 + 5e-3), rel=1e-12)
    peer.destroy(inst.piezo_pub)
    peer.destroy(inst.pressure_pub)
    peer.destroy(topic)


@pytest.mark.timeout(60)
def test_area_modulus_scene_recomputes_the_geometry_with_pressure(start_node, peer, scenes):
    params = scenes["push_cantilever"]
    ns = "/svc_push"
    start_node(params, namespace=ns)
    r = call(peer, ns, 0.0)
    assert r["success"], r["message"]
    assert_calibration(r, bfp_stiffness(params), "K_A scene at dp")
    r2 = call(peer, ns, 2 * nh.PRESSURE)
    assert r2["success"], r2["message"]
    assert_calibration(r2, bfp_stiffness(params, 2 * nh.PRESSURE), "K_A scene at 2 dp")
    # With K_A the area stretches with dp: not a plain proportion any more.
    assert r2["k_eq29"] / r["k_eq29"] != pytest.approx(2.0, rel=1e-6)
    assert r2["projection_length"] != pytest.approx(r["projection_length"], rel=1e-6)


@pytest.mark.timeout(60)
def test_impossible_request_fails_with_a_reason_and_the_node_carries_on(start_node, peer, scenes):
    ns = "/svc_bad"
    node = start_node(scenes["bfp_pull"], namespace=ns)
    for p in (-100.0, math.inf):
        r = call(peer, ns, p)
        assert not r["success"], f"pressure {p}: {r}"
        assert r["message"], "a refusal says why"
    r = call(peer, ns, 0.0)
    assert r["success"] and r["pressure"] == nh.PRESSURE
    assert node.alive()
