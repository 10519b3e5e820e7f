"""No sample lost: a fake instrument streaming 1 kHz for 10 s (a separate
process, as a lab driver would be) gets one estimate per sample from the node,
every stamp exactly once, in order, and a wrench for every valid one."""
import json

import pytest

import fake_instrument as fi
import node_harness as nh

DOMAIN = 177
RATE, SECONDS = 1000, 10


@pytest.mark.timeout(90)
def test_1khz_for_10s_loses_nothing(start_node, start_instrument, peer, scenes):
    from bfp_interfaces.msg import ForceEstimate
    from geometry_msgs.msg import WrenchStamped

    ns = "/thr"
    node = start_node(scenes["bfp_pull"], namespace=ns)
    est = peer.collect(ForceEstimate, f"{ns}/force/estimate", keep=lambda m: (fi.stamp_ns(m.header), m.valid))
    wr = peer.collect(WrenchStamped, f"{ns}/force/wrench", keep=lambda m: fi.stamp_ns(m.header))
    try:
        peer.wait_matched(subscriptions=[est, wr])
        nh.probe(peer, ns, [est, wr])  # the node's writers see our readers too
        n = RATE * SECONDS
        start_ns = 1_700_000_000 * 10**9
        p = start_instrument("--wave", "triangle", "--amplitude", "2e-6", "--offset=-2e-7", "--period", "1",
                             "--rate", str(RATE), "--count", str(n), "--stamp", "synthetic",
                             "--stamp-start", "1700000000", "--pressure-steps", "245.16625,300",
                             "--pressure-dwell", "2.5", "--pressure-rate", "10", "--wait-subscribers", "1",
                             "--linger", "1.0", "--quiet", namespace=ns)
        out, err = p.communicate(timeout=60)
        assert p.returncode == 0, err
        summary = json.loads(out.strip().splitlines()[-1])
        assert summary["piezo_total"] == n and summary["pressure"] == 100
        got = est.wait_for(lambda xs: sum(1 for s, _ in xs if not nh.is_probe(s)) >= n, 30, f"{n} estimates")
        got = [x for x in got if not nh.is_probe(x[0])]
        stamps = [s for s, _ in got]
        expected = [start_ns + i * 1_000_000 for i in range(n)]
        lost = sorted(set(expected) - set(stamps))
        assert len(lost) == 0, f"{len(lost)} samples lost, first {lost[:5]}"
        assert len(stamps) == n, f"{len(stamps) - n} duplicate or foreign estimates"
        assert stamps == expected, "estimates out of order"
        valid = [s for s, v in got if v]
        assert len(valid) == n, "every sample of this stream has a solution"
        wr.wait_for(lambda xs: sum(1 for s in xs if not nh.is_probe(s)) >= len(valid), 20,
                    "a wrench per valid estimate")
        assert sorted(s for s in wr.snapshot() if not nh.is_probe(s)) == sorted(valid)
        assert node.alive()
    finally:
        peer.destroy(est)
        peer.destroy(wr)
