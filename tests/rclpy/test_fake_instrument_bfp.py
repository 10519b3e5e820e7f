"""The fake instrument's BFP cycle mode (the contact-event tests' input):
its schedule says what its truth says, its Bell bonds have the Bell
model's rupture forces and lifetimes, and its force -> position conversion
is the node's own model (`bfp_force`'s `Scene.solve`, which is `bfp solve
--deflection`, maps the positions back to the scheduled forces). No DDS."""
import math
import random
import statistics

import bfp_force
import pytest

import fake_instrument as fi
import node_harness as nh

DOMAIN = 191
PN = 1e-12


def test_the_schedule_is_what_its_truth_says():
    cfg = fi.BfpSettings(cycles=12, loading_rates=(1e-10, 1e-9), clamp_forces=(0.0, 0.0, 2e-11),
                         bond_probability=0.7, bell=(0.1, 6e-12), min_rupture_force=15e-12,
                         lifetime_range=(0.05, 1.0), seed=5)
    forces, truths, stamps = fi.bfp_schedule(cfg, start_s=100.0)
    assert len(forces) == len(stamps) and len(truths) == 12
    assert all(b - a == 1_000_000 for a, b in zip(stamps, stamps[1:]))
    index = {s: i for i, s in enumerate(stamps)}
    kinds = {c.kind for c in truths}
    assert kinds == {"none", "ramp", "clamp"}, kinds
    for c in truths:
        # The contact: 0 before its start, compressive after, back to 0 at its end.
        i0 = math.ceil((c.contact_start - 100.0) * 1000 - 1e-6)
        assert forces[i0 - 1] == 0.0 and forces[i0] < 0.0
        i1 = math.floor((c.contact_end - 100.0) * 1000 + 1e-6)
        assert forces[i1] < 0.0 and forces[i1 + 1] >= 0.0
        assert min(forces[i0:i1 + 1]) == pytest.approx(c.compressive_force)
        if not c.bond:
            assert forces[i1 + 1] == 0.0
            continue
        k = index[c.rupture_stamp_ns]
        assert forces[k] == c.rupture_force > 0 and forces[k + 1] == 0.0
        assert c.rupture_force >= cfg.min_rupture_force - 1e-18 or c.kind == "clamp"
        if c.kind == "clamp":
            assert c.rupture_force == c.clamp_force == 2e-11
            assert 0.05 <= c.lifetime <= 1.0
            held = round(c.lifetime * 1000)
            assert all(f == c.clamp_force for f in forces[k - held + 1:k + 1])
        else:
            # A ramp at the loading rate up to the rupture.
            assert forces[k] - forces[k - 1] == pytest.approx(c.loading_rate * 1e-3, rel=1e-9)


def test_bell_bonds_break_as_the_bell_model_says():
    rng = random.Random(3)
    k0, fb, rate = 0.1, 6e-12, 3e-10
    draws = [fi._bell_force(rng, rate, k0, fb) for _ in range(4000)]
    # Median of f = f_b ln(1 + (r / (k0 f_b)) ln 2).
    want = fb * math.log(1 + rate / (k0 * fb) * math.log(2))
    assert statistics.median(draws) == pytest.approx(want, rel=0.03)
    # At a clamp the lifetime is exponential with mean 1 / (k0 exp(F / f_b)).
    cfg = fi.BfpSettings(cycles=1000, loading_rates=(1e-9,), clamp_forces=(2e-11,), bond_probability=1.0,
                         bell=(k0, fb), min_rupture_force=2e-11, seed=8, baseline_time=0.11,
                         contact_times=(0.01,))
    _, truths, _ = fi.bfp_schedule(cfg)
    life = [c.lifetime for c in truths if c.kind == "clamp"]
    assert len(life) == 1000
    # 1000 exponentials: the mean within 10 % (3 standard errors), at 1 ms resolution.
    assert statistics.mean(life) == pytest.approx(1 / (k0 * math.exp(2e-11 / fb)), rel=0.10)


@pytest.mark.timeout(120)
def test_positions_are_the_nodes_own_deflections_for_the_forces(scenes):
    conv = fi.ForceToPosition(str(scenes["bfp_pull"]), -25e-12, 45e-12)
    scene = bfp_force.Scene.from_params_file(str(scenes["bfp_pull"]))
    for f in (-20e-12, -3.3e-12, 0.0, 7.7e-12, 25e-12, 41e-12):
        x = conv.position(f)
        assert scene.solve(deflection=x, tier="exact")["force"] == pytest.approx(f, abs=1e-5 * PN)
    # A scene that cannot pull is refused with a reason.
    with pytest.raises(RuntimeError, match="pushes and pulls"):
        fi.ForceToPosition(str(scenes["push_cantilever"]), -2e-11, 2e-11)


def test_command_line_refuses_bad_bfp_settings(start_instrument):
    for bad in (["--loading-rates", "0"], ["--bell", "1"], ["--bond-probability", "2"]):
        p = start_instrument("--wave", "bfp", *bad)
        _, err = p.communicate(timeout=30)
        assert p.returncode == 2, (bad, err)
