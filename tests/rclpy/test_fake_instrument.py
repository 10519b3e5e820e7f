"""The fake instrument itself (the other tests' input, and a demo): its
waveforms, its garbage, and that an rclpy subscriber gets exactly what it says
it published, with the header stamps it reports, both as a module and as the
command-line program. No bfp_force_node involved."""
import json
import math

import pytest

import fake_instrument as fi
import node_harness as nh

DOMAIN = 180


def test_waveforms_have_the_documented_shape():
    r = fi.waveform("ramp", rate=100, duration=1.0, amplitude=2e-7, offset=1e-8)
    assert len(r) == 100 and r[0] == 1e-8 and r[-1] == pytest.approx(2.1e-7, rel=1e-12)
    assert all(b > a for a, b in zip(r, r[1:]))
    t = fi.waveform("triangle", rate=100, duration=2.0, amplitude=1e-7, period=1.0)
    assert len(t) == 200 and max(t) == pytest.approx(1e-7) and min(t) == 0.0
    assert t[50] == pytest.approx(1e-7) and t[100] == pytest.approx(0.0, abs=1e-20)
    s = fi.waveform("steps", rate=10, duration=3.0, period=1.0, levels=[0.0, 5e-8, -5e-8])
    assert s[:10] == [0.0] * 10 and s[10:20] == [5e-8] * 10 and s[20:] == [-5e-8] * 10
    sn = fi.waveform("sine", rate=100, duration=1.0, amplitude=1e-7, period=1.0)
    assert sn[25] == pytest.approx(1e-7) and sn[75] == pytest.approx(-1e-7)
    assert fi.waveform("constant", rate=5, duration=1.0, offset=3e-8) == [3e-8] * 5
    with pytest.raises(ValueError):
        fi.waveform("square", rate=5, duration=1.0)


def test_stamps_round_trip_and_the_synthetic_clock_is_exact():
    clock = fi.SyntheticClock(start_ns=1_700_000_000_999_999_000, rate=1000)
    a, b, c = clock(), clock(), clock()
    assert (b - a, c - b) == (1_000_000, 1_000_000)
    st = fi.to_stamp(b)
    assert (st.sec, st.nanosec) == (1_700_000_001, 999_000)
    assert fi.stamp_ns(st) == b


def test_garbage_messages_are_the_garbage_they_claim(domain):
    peer = nh.Peer(domain, name="garbage_maker")
    try:
        inst = fi.FakeInstrument(peer.node, joint="z_piezo")
        nan = inst.garbage_msg("nan-position", 5)
        assert nan.name == ["z_piezo"] and math.isnan(nan.position[0])
        assert math.isinf(inst.garbage_msg("inf-position", 5).position[0])
        miss = inst.garbage_msg("missing-joint", 5)
        assert "z_piezo" not in miss.name and len(miss.position) == 1
        empty = inst.garbage_msg("empty", 5)
        assert list(empty.name) == [] and list(empty.position) == []
        nopos = inst.garbage_msg("no-positions", 5)
        assert list(nopos.name) == ["z_piezo"] and list(nopos.position) == []
        assert inst.garbage_msg("negative-pressure", 5).fluid_pressure < 0
        assert inst.garbage_msg("zero-pressure", 5).fluid_pressure == 0
        assert math.isnan(inst.garbage_msg("nan-pressure", 5).fluid_pressure)
        assert math.isinf(inst.garbage_msg("inf-pressure", 5).fluid_pressure)
        extra = fi.FakeInstrument(peer.node, joint="piezo", extra_joints=["x", "y"], extra_first=True)
        m = extra.position_msg(2e-7, 7)
        assert list(m.name) == ["x", "y", "piezo"] and list(m.position) == [1.0, 2.0, 2e-7]
        assert fi.stamp_ns(m.header) == 7
    finally:
        peer.close()


def test_module_stream_arrives_whole_with_its_stamps(peer):
    from sensor_msgs.msg import FluidPressure, JointState

    ns = "/fi_module"
    got = peer.collect(JointState, f"{ns}/piezo/position",
                       keep=lambda m: (fi.stamp_ns(m.header), list(m.name), list(m.position)))
    pres = peer.collect(FluidPressure, f"{ns}/pipette/pressure",
                        keep=lambda m: (fi.stamp_ns(m.header), m.fluid_pressure))
    src = nh.Peer(peer.domain, name="fake_instrument", namespace=ns)
    try:
        inst = fi.FakeInstrument(src.node, clock=fi.SyntheticClock(rate=2000))
        assert inst.wait_for_subscribers(timeout=10)
        peer.wait_matched(subscriptions=[got, pres])
        inst.publish_pressure(nh.PRESSURE)
        xs = fi.waveform("triangle", rate=2000, duration=0.5, amplitude=1e-7, period=0.25)
        stamps = inst.stream(xs, rate=2000, garbage=["missing-joint", "nan-pressure"], garbage_every=100)
        assert len(stamps) == len(xs) == inst.published.piezo_total
        items = got.wait_count(len(xs), timeout=20)
        assert [s for s, _, _ in items] == stamps  # all, in order
        good = dict(inst.published.piezo)
        bad = dict(inst.published.garbage)
        for s, names, pos in items:
            if s in good:
                assert names == ["piezo"] and pos == [good[s]]
            else:
                assert bad[s] == "missing-joint" and "piezo" not in names
        assert sum(1 for k in bad.values() if k == "missing-joint") == len(xs) // 200
        pressures = pres.wait_count(1 + len(xs) // 200, timeout=10)
        assert pressures[0][1] == nh.PRESSURE
        assert sum(1 for _, p in pressures if math.isnan(p)) == len(xs) // 200
    finally:
        src.close()


def test_command_line_instrument_publishes_what_its_summary_says(peer, start_instrument, tmp_path):
    from sensor_msgs.msg import FluidPressure, JointState

    ns = "/fi_cli"
    got = peer.collect(JointState, f"{ns}/piezo/position",
                       keep=lambda m: (fi.stamp_ns(m.header), list(m.name), list(m.position)))
    pres = peer.collect(FluidPressure, f"{ns}/pipette/pressure", keep=lambda m: m.fluid_pressure)
    log = tmp_path / "published.jsonl"
    p = start_instrument("--wave", "ramp", "--rate", "500", "--count", "300", "--amplitude", "3e-7",
                         "--joint", "stage_z", "--extra-joints", "stage_x",
                         "--pressure-steps", "245.16625,300", "--pressure-dwell", "0.3",
                         "--pressure-rate", "50", "--pressure-offset", "1000",
                         "--stamp", "synthetic", "--stamp-start", "1234.5",
                         "--wait-subscribers", "1", "--linger", "0.5", "--quiet", "--log", log,
                         namespace=ns)
    out, err = p.communicate(timeout=40)
    assert p.returncode == 0, err
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["piezo"] == summary["piezo_total"] == 300
    assert summary["first_stamp_ns"] == 1_234_500_000_000
    assert summary["last_stamp_ns"] == 1_234_500_000_000 + 299 * 2_000_000
    items = got.wait_count(300, timeout=10)
    assert [s for s, _, _ in items] == [1_234_500_000_000 + i * 2_000_000 for i in range(300)]
    assert all(n == ["stage_z", "stage_x"] for _, n, _ in items)
    assert items[0][2][0] == 0.0 and items[-1][2][0] == pytest.approx(3e-7)
    ps = pres.wait_count(summary["pressure"], timeout=10)
    assert len(ps) == summary["pressure"] == 30
    assert set(ps) == {1245.16625, 1300.0}
    logged = [json.loads(l) for l in log.read_text().splitlines()]
    assert sum(1 for r in logged if r["topic"] == fi.PIEZO_TOPIC) == 300


def test_command_line_help_and_bad_arguments(start_instrument):
    p = start_instrument("--help")
    out, _ = p.communicate(timeout=30)
    assert p.returncode == 0 and "--garbage" in out and "piezo/position" in out
    p = start_instrument("--garbage", "volcano")
    _, err = p.communicate(timeout=30)
    assert p.returncode == 2 and "unknown garbage kind" in err
