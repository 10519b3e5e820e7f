"""/diagnostics of the node: about 1 Hz and at once on a change; WARN before
the first pressure, past the force maximum; ERROR on bad input, no solution
and a rejected pressure; back to OK after good input. Only one node runs in
this module's domain at a time, and its status names it."""
import time

import pytest

import node_harness as nh

DOMAIN = 175
OK, WARN, ERROR = 0, 1, 2
NAME = "diag_probe"
NS = "/diag"


def status_record(m):
    t = time.monotonic()
    return [{"t": t, "level": int.from_bytes(s.level, "little") if isinstance(s.level, bytes) else s.level,
             "name": s.name, "message": s.message, "hardware_id": s.hardware_id,
             "values": {kv.key: kv.value for kv in s.values}} for s in m.status]


@pytest.fixture(scope="module")
def diag(module_starter, peer, tmp_path_factory):
    from diagnostic_msgs.msg import DiagnosticArray

    # The joint named, so a JointState without it is bad input (with the
    # default "" the first entry is used whatever its name).
    params = nh.write_params(tmp_path_factory.mktemp("diag") / "pull.yaml", "bfp_pull", piezo_joint="piezo")

    col = peer.collect(DiagnosticArray, "/diagnostics", qos=nh.reliable_qos(100), keep=status_record)
    node = module_starter.node(params, namespace=NS, node_name=NAME)
    rig = nh.Rig(peer, NS).wait_matched()
    peer.wait_matched(subscriptions=[col])
    yield node, rig, col
    rig.close()
    peer.destroy(col)


def ours(col):
    """Our node's statuses, in arrival order."""
    return [s for arr in col.snapshot() for s in arr if NAME in s["name"] or NAME in s["hardware_id"]]


def wait_level(col, level, timeout, since=0.0, text=None):
    def seen(_):
        return any(s["level"] == level and s["t"] >= since and (text is None or text in s["message"].lower())
                   for s in ours(col))
    try:
        col.wait_for(seen, timeout, f"level {level}" + (f" with {text!r}" if text else ""))
    except nh.HarnessError as e:
        raise AssertionError(f"{e}; ours: {[(s['level'], s['message']) for s in ours(col)][-5:]}; "
                             f"all names: {sorted({s['name'] for a in col.snapshot() for s in a})}")
    return next(s for s in ours(col) if s["level"] == level and s["t"] >= since)


@pytest.mark.timeout(60)
def test_1_before_any_pressure_warn_no_pressure_yet_at_about_1_hz(diag):
    node, rig, col = diag
    e = rig.send_one(1.0e-7)
    assert e["valid"] and e["status"] == nh.NO_PRESSURE_YET, e
    assert e["pressure"] == nh.PRESSURE and e["message"]
    s = wait_level(col, WARN, 5, text="pressure")
    assert s["message"]
    # Periodic: at least 3 more within ~3.5 s, about 1 s apart.
    t0 = time.monotonic()
    col.wait_for(lambda _: sum(1 for s in ours(col) if s["t"] > t0) >= 3, 6, "3 periodic statuses")
    ts = [s["t"] for s in ours(col) if s["t"] > t0]
    assert len(ts) <= 6, "far more than 1 Hz with nothing changing"


@pytest.mark.timeout(60)
def test_2_good_pressure_and_sample_give_ok(diag):
    node, rig, col = diag
    rig.set_pressure(nh.PRESSURE)
    t = time.monotonic()
    e = rig.send_one(1.0e-7)
    assert e["valid"] and e["status"] == nh.OK, e
    wait_level(col, OK, 3, since=t)


@pytest.mark.timeout(60)
@pytest.mark.parametrize("kind", ["nan-position", "missing-joint", "empty", "no-positions"])
def test_3_bad_input_is_an_error_at_once_and_good_input_clears_it(diag, kind):
    node, rig, col = diag
    t = time.monotonic()
    e = rig.garbage(kind)
    assert not e["valid"] and e["status"] == nh.BAD_INPUT, e
    s = wait_level(col, ERROR, 3, since=t)
    assert s["message"]
    # "On change": well before the next 1 Hz tick would be due on average.
    assert s["t"] - t < 0.5, f"ERROR came {s['t'] - t:.2f} s after the bad sample"
    t = time.monotonic()
    e = rig.send_one(1.0e-7)
    assert e["valid"] and e["status"] == nh.OK
    s = wait_level(col, OK, 3, since=t)
    assert s["t"] - t < 0.5, f"OK came {s['t'] - t:.2f} s after the good sample"


@pytest.mark.timeout(60)
@pytest.mark.parametrize("kind", ["negative-pressure", "nan-pressure", "zero-pressure"])
def test_4_rejected_pressure_is_an_error_and_the_old_pressure_stays(diag, kind):
    node, rig, col = diag
    t = time.monotonic()
    rig.garbage(kind)
    s = wait_level(col, ERROR, 3, since=t, text="pressure")
    e = rig.send_one(1.0e-7)
    assert e["valid"] and e["pressure"] == nh.PRESSURE, e
    t = time.monotonic()
    rig.set_pressure(nh.PRESSURE)
    rig.send_one(1.0e-7)
    wait_level(col, OK, 3, since=t)


@pytest.mark.timeout(60)
def test_5_past_force_maximum_warns_and_no_solution_errors(diag):
    node, rig, col = diag
    t = time.monotonic()
    e = rig.send_one(3.0e-6)  # past f_max (~2.9 um), a shape still exists
    assert e["status"] == nh.PAST_FORCE_MAXIMUM, e
    wait_level(col, WARN, 3, since=t)
    t = time.monotonic()
    e = rig.send_one(5.0e-6)  # no shape
    assert not e["valid"] and e["status"] in (nh.NO_SOLUTION, nh.PAST_FORCE_MAXIMUM), e
    if e["status"] == nh.NO_SOLUTION:
        wait_level(col, ERROR, 3, since=t)
    t = time.monotonic()
    rig.send_one(1.0e-7)
    wait_level(col, OK, 3, since=t)
    assert node.alive()


@pytest.mark.timeout(30)
def test_6_statuses_name_the_node(diag):
    node, rig, col = diag
    mine = ours(col)
    assert mine, f"no status names {NAME}: {sorted({s['name'] for a in col.snapshot() for s in a})}"
    assert all(s["level"] in (OK, WARN, ERROR) for s in mine)


HOPS = ("queue", "compute", "publish", "node")


@pytest.mark.timeout(60)
def test_7_hop_breakdown_keys_are_numeric_and_ordered(diag):
    """The per-sample hop timing (src/ros/hops.rs): every status carries
    hop_samples and hop_{queue,compute,publish,node}_us_{p50,p99,max}; in a
    period with samples they are integers with p50 <= p99 <= max, and no
    hop's p50 exceeds the in-node total's max. Values are not bounded here:
    latencies are benchmark figures (scripts/bench-load.sh)."""
    node, rig, col = diag
    rig.set_pressure(nh.PRESSURE)
    t = time.monotonic()
    rig.send([1.0e-7] * 200, rate=400.0)

    def with_samples(_):
        return any(s["t"] >= t and int(s["values"].get("hop_samples", "0") or 0) > 0 for s in ours(col))
    col.wait_for(with_samples, 10, "a status with hop_samples > 0")
    statuses = [s for s in ours(col) if s["t"] >= t]
    for s in statuses:
        v = s["values"]
        assert "hop_samples" in v, sorted(v)
        for hop in HOPS:
            for q in ("p50", "p99", "max"):
                assert f"hop_{hop}_us_{q}" in v, (hop, q, sorted(v))
    s = next(s for s in statuses if int(s["values"]["hop_samples"]) > 0)
    v = {k: int(x) for k, x in s["values"].items() if k.startswith("hop_")}
    assert 0 < v["hop_samples"] <= 200, v
    for hop in HOPS:
        p50, p99, mx = (v[f"hop_{hop}_us_{q}"] for q in ("p50", "p99", "max"))
        assert 0 <= p50 <= p99 <= mx, (hop, v)
        assert p50 <= v["hop_node_us_max"], (hop, v)
    assert node.alive()
