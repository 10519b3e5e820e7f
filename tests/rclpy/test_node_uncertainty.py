"""The calibration uncertainty end to end (issue 17): a node given `*_sigma`
scene keys publishes, for every estimate, the `force_uncertainty` that
`bfp solve --tier T --json` computes for the same displacement (T the tier
the node used for that sample; relative 1e-6 where both compute the same
thing, and the table and linear tiers within 1 % of the exact tier), the
`k_eq29_uncertainty` of `bfp stiffness --json` on the `stiffness` topic and
from `recompute_stiffness` (at the measured and at a requested pressure);
NaN everywhere without sigmas; /diagnostics WARN when the tier's bound
exceeds a tenth of the uncertainty (the linear tier far out) or where the
linear propagation is not to be trusted (near the force maximum), OK
otherwise. The pull scene (fixed contact) and the cantilever push (free
contact, K_A, series spring, piezo_sign -1: every input has a sigma)."""
import math
import time

import bfp_force
import pytest

import node_harness as nh

DOMAIN = 205
OK, WARN, ERROR = 0, 1, 2

# About a pixel of the video for every length, 2 Pa of pressure offset, 1 %
# of the length calibration, 5 nm of piezo zero.
SIGMAS = dict(pipette_radius_sigma=1.0e-7, cell_radius_sigma=1.0e-7, contact_radius_sigma=1.0e-7,
              projection_length_sigma=2.0e-7, pressure_sigma=2.0, piezo_zero_sigma=5.0e-9,
              length_scale_sigma=0.01)
PUSH_SIGMAS = dict(SIGMAS, area_modulus_sigma=0.05, series_stiffness_sigma=2.0e-4)


def solve(params, x, tier):
    """`bfp solve --params FILE --deflection X --tier T --json`, from `bfp_force`."""
    return bfp_force.Scene.from_params_file(str(params)).solve(deflection=x, tier=tier)


def stiffness(params, pressure=None):
    """`bfp stiffness --params FILE [--pressure P] --json`, from `bfp_force`."""
    return bfp_force.Scene.from_params_file(str(params)).stiffness(pressure=pressure)


def status_record(m):
    t = time.monotonic()
    return [{"t": t, "level": int.from_bytes(s.level, "little") if isinstance(s.level, bytes) else s.level,
             "message": s.message, "hardware_id": s.hardware_id,
             "values": {kv.key: kv.value for kv in s.values}} for s in m.status]


class Run:
    """A node on `params` in `ns`, and a rig to feed it."""

    def __init__(self, starter, peer, params, ns):
        self.params, self.ns = params, ns
        self.node = starter.node(params, namespace=ns)
        self.rig = nh.Rig(peer, ns).wait_matched()
        self.rig.set_pressure(nh.PRESSURE)

    def close(self):
        self.rig.close()


@pytest.fixture(scope="module")
def runs(module_starter, peer, tmp_path_factory):
    d = tmp_path_factory.mktemp("unc")
    made = {}

    def get(key):
        if key not in made:
            scene, tier, sigmas = {
                "pull_exact": ("bfp_pull", "exact", SIGMAS),
                "pull_auto": ("bfp_pull", "auto", SIGMAS),
                "push_auto": ("push_cantilever", "auto", PUSH_SIGMAS),
                "pull_plain": ("bfp_pull", "auto", {}),
                "pull_linear": ("bfp_pull", "linear", SIGMAS),
            }[key]
            params = nh.write_params(d / f"{key}.yaml", scene, tier=tier, **sigmas)
            made[key] = Run(module_starter, peer, params, f"/unc_{key}")
        return made[key]

    yield get
    for r in made.values():
        r.close()


def check_against_bfp_solve(run, xs, positions, tiers_seen):
    estimates = run.rig.send(positions, rate=100)
    problems = []
    for x, e in zip(xs, estimates):
        assert e["valid"], (x, e)
        u = e["force_uncertainty"]
        assert math.isfinite(u) and u > 0, (x, e)
        tiers_seen.add(e["tier"])
        same = solve(run.params, x, e["tier"])
        exact = same if e["tier"] == "exact" else solve(run.params, x, "exact")
        # The CLI says the same force first (else the comparison means nothing).
        if not math.isclose(e["force"], same["force"], rel_tol=1e-6, abs_tol=1e-18):
            problems.append(f"X = {x:.4e}: force {e['force']!r} vs bfp solve --tier {e['tier']} {same['force']!r}")
        if not math.isclose(u, same["force_uncertainty"], rel_tol=1e-6):
            problems.append(f"X = {x:.4e} ({e['tier']}): force_uncertainty {u!r} vs bfp solve "
                            f"{same['force_uncertainty']!r} (rel {u / same['force_uncertainty'] - 1:.2e})")
        if not math.isclose(u, exact["force_uncertainty"], rel_tol=1e-2):
            problems.append(f"X = {x:.4e} ({e['tier']}): force_uncertainty {u!r} vs the exact tier's "
                            f"{exact['force_uncertainty']!r}")
        # A sigma is never a bound: the tier's numerical error is reported apart.
        assert e["force_error"] != u
    return estimates, problems


@pytest.mark.timeout(180)
@pytest.mark.parametrize("key", ["pull_exact", "pull_auto"])
def test_pull_force_uncertainty_equals_bfp_solve(runs, key):
    run = runs(key)
    xs = [-2.5e-7, 1.0e-7, 6.0e-7, 1.2e-6, 2.0e-6]
    seen = set()
    estimates, problems = check_against_bfp_solve(run, xs, xs, seen)
    assert problems == [], "\n".join(problems)
    if key == "pull_exact":
        assert seen == {"exact"}
    # The uncertainty grows with the force's size (every sigma of the
    # example cell moves the force in proportion, roughly).
    u = [e["force_uncertainty"] for e in estimates]
    assert u[1] < u[2] < u[3] < u[4], u


@pytest.mark.timeout(240)
def test_cantilever_push_force_uncertainty_equals_bfp_solve(runs):
    run = runs("push_auto")
    xs = [-1.0e-7, -4.0e-7, -8.0e-7]
    # piezo_sign -1, piezo_zero 0: X = -(position).
    seen = set()
    _, problems = check_against_bfp_solve(run, xs, [-x for x in xs], seen)
    assert problems == [], "\n".join(problems)


@pytest.mark.timeout(180)
@pytest.mark.parametrize("key", ["pull_auto", "push_auto"])
def test_k_eq29_uncertainty_on_the_topic_and_from_the_service_equals_bfp_stiffness(runs, peer, key):
    from bfp_interfaces.msg import Stiffness
    from bfp_interfaces.srv import RecomputeStiffness

    run = runs(key)
    want = stiffness(run.params)["k_eq29_uncertainty"]
    assert want is not None and want > 0
    topic = peer.collect(Stiffness, f"{run.ns}/stiffness", qos=nh.reliable_qos(10, transient_local=True),
                         keep=lambda m: (m.pressure, m.k_eq29, m.k_eq29_uncertainty))
    try:
        items = topic.wait_for(lambda xs: any(p == nh.PRESSURE for p, _, _ in xs), 20, "the calibration at dp")
        (_, k, uk) = [i for i in items if i[0] == nh.PRESSURE][-1]
        assert uk == pytest.approx(want, rel=1e-6), (uk, want)
        assert uk < k
        for pressure, want_p in ((0.0, want), (2 * nh.PRESSURE, stiffness(run.params, 2 * nh.PRESSURE))):
            r = peer.call(RecomputeStiffness, f"{run.ns}/recompute_stiffness",
                          RecomputeStiffness.Request(pressure=pressure), 20)
            assert r.success, r.message
            w = want_p if pressure == 0.0 else want_p["k_eq29_uncertainty"]
            assert r.k_eq29_uncertainty == pytest.approx(w, rel=1e-6), (pressure, r.k_eq29_uncertainty, w)
        # The service republished the last one on the topic, too.
        topic.wait_for(lambda xs: any(p == 2 * nh.PRESSURE for p, _, _ in xs), 10, "the calibration at 2 dp")
    finally:
        peer.destroy(topic)


@pytest.mark.timeout(120)
def test_without_sigmas_every_uncertainty_is_nan(runs, peer):
    from bfp_interfaces.srv import RecomputeStiffness

    run = runs("pull_plain")
    for e in run.rig.send([-2e-7, 0.0, 1e-6], rate=100):
        assert e["valid"] and math.isnan(e["force_uncertainty"]), e
    r = peer.call(RecomputeStiffness, f"{run.ns}/recompute_stiffness", RecomputeStiffness.Request(pressure=0.0), 20)
    assert r.success and r.k_eq29 > 0 and math.isnan(r.k_eq29_uncertainty), r


def our_statuses(col, run):
    return [s for arr in col.snapshot() for s in arr if s["hardware_id"].startswith(run.ns + "/")]


def status_after(col, run, e, level=None, timeout=15.0):
    """The first status of run's node that reports estimate e as its last
    valid one (its force_uncertainty, printed exactly) and, if given, has
    `level` (a change of level is published at once, else at 1 Hz)."""
    def match(s):
        v = s["values"].get("force_uncertainty")
        return v is not None and float(v) == e["force_uncertainty"] and (level is None or s["level"] == level)
    try:
        col.wait_for(lambda _: any(match(s) for s in our_statuses(col, run)), timeout,
                     f"a status after the estimate at {e['deflection']:.3e} m")
    except nh.HarnessError as err:
        raise AssertionError(f"{err}; ours: {[(s['level'], s['message']) for s in our_statuses(col, run)][-5:]}")
    return next(s for s in our_statuses(col, run) if match(s))


@pytest.mark.timeout(180)
def test_diagnostics_warn_when_the_tier_is_the_weak_link_or_the_uncertainty_untrusted(runs, peer):
    from diagnostic_msgs.msg import DiagnosticArray

    col = peer.collect(DiagnosticArray, "/diagnostics", qos=nh.reliable_qos(200), keep=status_record)
    try:
        peer.wait_matched(subscriptions=[col])
        # The linear tier near f = 0: its bound is far below a tenth of
        # sigma_f (about 2 % of f here): OK.
        lin = runs("pull_linear")
        (e,) = lin.rig.send([2.0e-8], rate=100)
        assert e["tier"] == "linear" and e["force_error"] < 0.1 * e["force_uncertainty"], e
        s = status_after(col, lin, e)
        assert s["level"] == OK, s
        assert int(s["values"]["weak_tier_samples"]) == 0, s
        # Far out the spring is off by tens of percent: the tier, not the
        # calibration, limits the force.
        (e,) = lin.rig.send([2.0e-6], rate=100)
        assert e["force_error"] > 0.1 * e["force_uncertainty"], e
        s = status_after(col, lin, e)
        assert s["level"] == WARN and "limits the force" in s["message"] and "linear" in s["message"], s
        assert int(s["values"]["weak_tier_samples"]) >= 1
        # The exact tier near the force maximum: sigma_f reaches past f_max,
        # the linear propagation cannot vouch for it.
        ex = runs("pull_exact")
        (e,) = ex.rig.send([2.85e-6], rate=100)
        assert e["valid"], e
        s = status_after(col, ex, e)
        assert s["level"] == WARN and "uncertainty untrusted" in s["message"], s
        assert int(s["values"]["uncertainty_untrusted_samples"]) >= 1
        # Back to a small deflection: OK again.
        (e,) = ex.rig.send([1.0e-7], rate=100)
        assert status_after(col, ex, e)["level"] == OK
    finally:
        peer.destroy(col)
