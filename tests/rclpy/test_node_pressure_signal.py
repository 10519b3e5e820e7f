"""Pressure as a signal (issue 9): a transducer's pressure moves a few tenths
of a pascal from sample to sample, or drifts. For a K_A scene and an
adhesion scene, the node is driven with a quiet, a noisy (0.5 Pa at 100 Hz)
and a drifting pressure while piezo samples stream: every sample is answered
validly (the latency under noise is scripts/bench-load.sh's figure), and
the forces are those of the exact solve at the pressure each estimate
reports (`bfp solve --pressure P --tier exact`)."""
import math
import random
import time

import pytest

import fake_instrument as fi
import node_harness as nh

DOMAIN = 186
RATE = 200.0        # piezo samples per second (the Python side's pace)
SECONDS = 3.0
PRESSURE_RATE = 100.0


def record(m):
    return {"stamp_ns": fi.stamp_ns(m.header), "t": time.monotonic(), "valid": m.valid,
            "force": m.force, "pressure": m.pressure, "tier": m.tier, "status": m.status,
            "error_bound": m.error_bound, "force_error": m.force_error,
            "deflection": m.deflection, "contact_radius": m.contact_radius, "message": m.message}


def stream(inst, estimates, positions, pressure_of):
    """Publishes the positions at RATE and a pressure at PRESSURE_RATE
    (pressure_of(t) in Pa); returns {stamp: (send time, position)}."""
    sent = {}
    t0 = time.monotonic()
    next_p = 0.0
    for i, x in enumerate(positions):
        due = t0 + i / RATE
        while time.monotonic() < due:
            time.sleep(min(0.001, max(0.0, due - time.monotonic())))
        now = time.monotonic() - t0
        while next_p <= now:
            inst.publish_pressure(pressure_of(next_p))
            next_p += 1.0 / PRESSURE_RATE
        s = inst.publish_position(x)
        sent[s] = (time.monotonic(), x)
    return sent


def run_phase(rig, positions, pressure_of, timeout=20.0):
    sent = stream(rig.inst, rig.estimates, positions, pressure_of)
    got = rig.estimates_for(list(sent), timeout)
    latency = sorted((e["t"] - sent[e["stamp_ns"]][0]) * 1e3 for e in got)
    return got, [sent[e["stamp_ns"]][1] for e in got], latency


def p99(xs):
    return xs[min(len(xs) - 1, int(round(0.99 * (len(xs) - 1))))]


@pytest.mark.timeout(240)
@pytest.mark.parametrize("scene,amplitude", [("push_cantilever", 4e-7), ("adhesion", -3e-7)])
def test_noisy_and_drifting_pressure(start_node, peer, reference, tmp_path, scene, amplitude):
    params = nh.write_params(tmp_path / f"{scene}.yaml", scene)
    ns = f"/sig_{scene}"
    node = start_node(params, namespace=ns)
    rig = nh.Rig(peer, ns, start_s=1.71e9, rate=RATE)
    # Receipt times too: the latency of each sample.
    from bfp_interfaces.msg import ForceEstimate
    peer.destroy(rig.estimates)
    rig.estimates = peer.collect(ForceEstimate, f"{ns}/force/estimate", keep=record)
    try:
        rig.wait_matched()
        rig.set_pressure(nh.PRESSURE, probe=0.0)
        n = int(RATE * SECONDS)
        # A triangle over the scene's working range (a push for both).
        positions = [amplitude * (1 - abs(2 * ((i / RATE) % 1.0) - 1)) for i in range(n)]
        quiet, _, lat_quiet = run_phase(rig, positions, lambda t: nh.PRESSURE)
        rng = random.Random(9)
        noisy, x_noisy, lat_noisy = run_phase(rig, positions, lambda t: nh.PRESSURE + rng.gauss(0.0, 0.5))
        drift, x_drift, _ = run_phase(rig, positions, lambda t: nh.PRESSURE * (1 + 0.02 * t / SECONDS))
        for name, items in (("quiet", quiet), ("noisy", noisy), ("drift", drift)):
            bad = [e for e in items if not e["valid"] or not math.isfinite(e["force"])]
            assert not bad, f"{name}: {len(bad)} invalid, first {bad[:2]}"
            assert all(math.isfinite(e["force_error"]) for e in items)
        pressures = {round(e["pressure"], 9) for e in noisy}
        assert len(pressures) > 20, f"the model follows the noisy pressure: {len(pressures)} pressures used"
        # Latency is a benchmark's figure (scripts/bench-load.sh checks the
        # noisy p99 against the quiet one's); here every sample is answered.
        assert len(noisy) == len(quiet) == n, (len(quiet), len(noisy), n)
        print(f"p99 latency quiet {p99(lat_quiet):.2f} ms, noisy {p99(lat_noisy):.2f} ms")
        # Forces: the exact solve at the pressure each estimate reports.
        sign = float(nh.scene_params(scene).get("piezo_sign", 1.0))
        picks = list(range(0, n, n // 20))
        for name, items, xs in (("noisy", noisy, x_noisy), ("drift", drift, x_drift)):
            for i in picks:
                e = items[i]
                r = reference.solve(params, sign * xs[i], pressure=e["pressure"])
                assert r["_rc"] == 0, r
                tol = max(e["force_error"] * 1.0001, nh.tolerance(r["force"], e))
                assert abs(e["force"] - r["force"]) <= tol, (
                    f"{name} #{i}: {e['tier']} force {e['force']!r} at {e['pressure']} Pa, "
                    f"exact {r['force']!r}, bound {e['force_error']!r}")
        assert node.alive()
    finally:
        rig.close()
