"""Bad input never kills the node and never yields a valid NaN; the fake
instrument dying (SIGKILL) and coming back, or another rig joining, leaves
the node estimating every sample of the new one; SIGINT and SIGTERM end it
cleanly with exit code 0, also in the middle of a stream."""
import json
import math
import signal
import time

import pytest

import fake_instrument as fi
import node_harness as nh

DOMAIN = 176


@pytest.mark.timeout(90)
def test_garbage_of_every_kind_is_reported_and_never_valid(start_node, peer, reference, scenes, tmp_path):
    ns = "/rob_garbage"
    # The joint named, so a JointState without it is bad input.
    node = start_node(nh.write_params(tmp_path / "pull.yaml", "bfp_pull", piezo_joint="piezo"), namespace=ns)
    rig = nh.Rig(peer, ns).wait_matched()
    try:
        rig.set_pressure(nh.PRESSURE)
        for kind in fi.PIEZO_GARBAGE:
            e = rig.garbage(kind)
            assert not e["valid"], (kind, e)
            assert e["status"] == nh.BAD_INPUT, (kind, e)
            assert e["message"], kind
        for kind in fi.PRESSURE_GARBAGE:
            rig.garbage(kind)
            e = rig.send_one(2.0e-7)  # the last good pressure stays in use
            assert e["valid"] and e["pressure"] == nh.PRESSURE, (kind, e)
        # Absurd deflections: out of every model's domain, never a valid NaN.
        for x in (1.0, -1.0, 1e300, -5e-6, 5e-6):
            e = rig.send_one(x)
            assert not e["valid"], (x, e)
            assert e["status"] in (nh.NO_SOLUTION, nh.PAST_FORCE_MAXIMUM, nh.BAD_INPUT), (x, e)
        # A garbage storm interleaved with good samples, at 1 kHz.
        xs = [1e-7 * (i % 7) for i in range(600)]
        stamps = rig.inst.stream(xs, 1000, garbage=list(fi.GARBAGE), garbage_every=5)
        est = rig.estimates_for(stamps, 20)
        bad = {s for s, k in rig.inst.published.garbage if k in fi.PIEZO_GARBAGE}
        good = dict(rig.inst.published.piezo)
        assert sum(1 for e in est if e["stamp_ns"] in bad) > 50
        for e in est:
            if e["stamp_ns"] in bad:
                assert not e["valid"] and e["status"] == nh.BAD_INPUT
            else:
                assert e["valid"] and math.isfinite(e["force"]), e
                assert e["force"] == pytest.approx(
                    reference.solve(scenes["bfp_pull"], good[e["stamp_ns"]])["force"],
                    rel=max(1e-6, e["error_bound"]), abs=1e-18)
        # NaN never marked valid, anywhere.
        assert all(math.isfinite(e["force"]) for e in rig.estimates.snapshot() if e["valid"])
        assert node.alive()
    finally:
        rig.close()


def instrument_args(start_s, count, rate=1000):
    return ["--wave", "triangle", "--amplitude", "1e-6", "--period", "0.5", "--rate", str(rate),
            "--count", str(count), "--stamp", "synthetic", "--stamp-start", repr(start_s),
            "--pressure-steps", "245.16625", "--pressure-rate", "20", "--wait-subscribers", "1",
            "--linger", "1.0", "--quiet"]


@pytest.mark.timeout(120)
def test_instrument_killed_and_restarted_node_keeps_estimating(start_node, start_instrument, peer, scenes):
    from bfp_interfaces.msg import ForceEstimate

    ns = "/rob_restart"
    node = start_node(scenes["bfp_pull"], namespace=ns)
    est = peer.collect(ForceEstimate, f"{ns}/force/estimate",
                       keep=lambda m: (fi.stamp_ns(m.header), m.valid, m.status))
    try:
        peer.wait_matched(subscriptions=[est])
        nh.probe(peer, ns, est)
        # First rig: SIGKILLed mid-stream (no goodbye on DDS).
        p1 = start_instrument(*instrument_args(1000.0, 20000), namespace=ns)
        est.wait_for(lambda xs: len(xs) >= 500, 20, "estimates from the first rig")
        p1.kill()
        p1.wait(5)
        assert node.alive()
        n_first = len(est)
        # Second rig, a new process with new stamps: every sample estimated.
        p2 = start_instrument(*instrument_args(2000.0, 2000), namespace=ns)
        out, err = p2.communicate(timeout=60)
        assert p2.returncode == 0, err
        summary = json.loads(out.strip().splitlines()[-1])
        assert summary["piezo_total"] == 2000
        second = est.wait_for(lambda xs: sum(1 for s, _, _ in xs if s >= 2000 * 10**9) >= 2000, 20,
                              "2000 estimates from the second rig")
        mine = [x for x in second if x[0] >= 2000 * 10**9]
        assert len(mine) == 2000 and len({s for s, _, _ in mine}) == 2000
        assert [s for s, _, _ in mine] == sorted(s for s, _, _ in mine)
        assert all(v and st == nh.OK for _, v, st in mine)
        assert n_first >= 500
        # Two rigs at once (a second driver joining): both streams estimated.
        p3 = start_instrument(*instrument_args(3000.0, 500, rate=500), namespace=ns)
        p4 = start_instrument(*instrument_args(4000.0, 500, rate=500), "--garbage", "nan-position",
                              "--garbage-every", "10", namespace=ns)
        for p in (p3, p4):
            _, err = p.communicate(timeout=60)
            assert p.returncode == 0, err
        both = est.wait_for(lambda xs: sum(1 for s, _, _ in xs if s >= 3000 * 10**9) >= 1000, 20,
                            "1000 estimates of two rigs")
        r3 = [x for x in both if 3000 * 10**9 <= x[0] < 4000 * 10**9]
        r4 = [x for x in both if x[0] >= 4000 * 10**9]
        assert len(r3) == 500 and all(v for _, v, _ in r3)
        assert len(r4) == 500 and sum(1 for _, v, st in r4 if not v and st == nh.BAD_INPUT) == 50
        assert node.alive()
        assert node.stop(signal.SIGINT) == 0
    finally:
        peer.destroy(est)


@pytest.mark.timeout(60)
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_ends_the_node_cleanly_with_exit_code_0(start_node, peer, sig, scenes):
    ns = f"/rob_sig_{sig.name.lower()}"
    node = start_node(scenes["bfp_pull"], namespace=ns)
    rig = nh.Rig(peer, ns).wait_matched()
    try:
        rig.set_pressure(nh.PRESSURE)
        assert rig.send_one(1e-7)["valid"]
        t = time.monotonic()
        rc = node.stop(sig, timeout=10)
        assert rc == 0, f"exit code {rc}:\n{node.output()}"
        assert time.monotonic() - t < 5, "slow shutdown"
        assert "panic" not in node.output().lower(), node.output()
        # It leaves the graph (a clean exit, not a lease timeout).
        peer.wait_graph(lambda: ("bfp_force_node", ns) not in peer.node.get_node_names_and_namespaces(),
                        10, "the node to leave the graph")
    finally:
        rig.close()


@pytest.mark.timeout(60)
def test_sigint_in_the_middle_of_a_10_khz_stream_exits_0(start_node, start_instrument, peer, scenes):
    ns = "/rob_sig_stream"
    node = start_node(scenes["bfp_pull"], namespace=ns)
    from bfp_interfaces.msg import ForceEstimate

    est = peer.collect(ForceEstimate, f"{ns}/force/estimate", keep=lambda m: (fi.stamp_ns(m.header), m.valid))
    try:
        peer.wait_matched(subscriptions=[est])
        nh.probe(peer, ns, est)
        p = start_instrument(*instrument_args(5000.0, 50000, rate=10000), namespace=ns)
        est.wait_for(lambda xs: len(xs) >= 1000, 20, "estimates flowing")
        rc = node.stop(signal.SIGINT, timeout=10)
        assert rc == 0, f"exit code {rc}:\n{node.output()}"
        p.kill()
        p.wait(5)
    finally:
        peer.destroy(est)
