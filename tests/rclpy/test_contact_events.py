"""Contact events (issue 11), live and offline, against known truth.

The fake instrument's BFP cycle mode makes a run with its own truth: 36
cycles at 1 kHz (stamps; published 4 times faster), bonds and no bonds
(Bell slip bonds), ramps to rupture at 100, 300 and 1000 pN/s and force
clamps at 20 and 25 pN with lifetimes, 1 nm of tracking noise on the bead
deflection (about 0.64 pN). The node (recording) turns it into forces and
events. Checked: every cycle found, bonds classified right, ramps told
from clamps, rupture forces within 3 pN, loading rates and lifetimes within
10 %, the impingement force and the contact times close; the live events
equal, field for field, `bfp analyze --events` of the recording (from the
recorded estimates, and from a re-analysis with the node's tier); the
summary on /diagnostics (cycles, adhesion frequency with its 95 % Wilson
interval, median rupture force) agrees with the events."""
import json
import math
import signal
import statistics
import subprocess
import time

import pytest

import fake_instrument as fi
import node_harness as nh

DOMAIN = 190
NS = "/ev"
START_S = 1_700_000_000
RATE = 1000
CYCLES = 36
NOISE_M = 1e-9
PN = 1e-12
# The run's design (the fake instrument's command line; its --truth is the truth).
RUN = ["--wave", "bfp", "--cycles", CYCLES, "--rate", RATE, "--speed", 4, "--seed", 11,
       "--bond-probability", 0.6, "--loading-rates", "1e-10,3e-10,1e-9",
       "--clamp-forces", "0,0,2e-11,2.5e-11", "--contact-times", "0.1,0.2,0.3",
       "--compressive-force", 20e-12, "--bell", "0.1,6e-12", "--min-rupture-force", 20e-12,
       "--lifetime-range", "0.05,1.0", "--tracking-noise", NOISE_M,
       "--stamp-start", START_S, "--pressure-steps", nh.PRESSURE, "--wait-subscribers", 1,
       "--wait-timeout", 40, "--linger", 1]


def secs(t):
    """A builtin_interfaces/Time in s as bfp analyze writes it (None for 0)."""
    return None if (t.sec == 0 and t.nanosec == 0) else t.sec + t.nanosec * 1e-9


def num(x):
    return None if isinstance(x, float) and math.isnan(x) else x


def event_record(m) -> dict:
    """A ContactEvent as a `bfp analyze --events --json` row."""
    d = {"stamp": secs(m.header.stamp)}
    for k in ("cycle", "contact_start", "contact_end", "contact_duration", "compressive_force",
              "compressive_force_error", "compressive_force_uncertainty", "contact_radius", "bond",
              "rupture_stamp", "rupture_force", "rupture_force_error", "rupture_force_uncertainty",
              "loading_rate", "loading_rate_error", "clamp_force", "clamp_force_error",
              "clamp_force_uncertainty", "lifetime", "noise", "baseline", "samples", "invalid_samples"):
        v = getattr(m, k)
        d[k] = secs(v) if hasattr(v, "nanosec") else num(v)
    return d


@pytest.fixture(scope="module")
def run(module_starter, peer, tmp_path_factory, scenes, binaries):
    """One recorded session: the truth, the live events, the diagnostics."""
    from bfp_interfaces.msg import ContactEvent, ForceEstimate
    from diagnostic_msgs.msg import DiagnosticArray

    d = tmp_path_factory.mktemp("events")
    bag = d / "bfp_cycles.mcap"
    truth_file = d / "truth.json"
    est = peer.collect(ForceEstimate, f"{NS}/force/estimate", raw=True, keep=nh.cdr_header_stamp_ns)
    ev = peer.collect(ContactEvent, f"{NS}/contact_events", qos=nh.reliable_qos(100, transient_local=True),
                      keep=event_record)
    diag = peer.collect(DiagnosticArray, "/diagnostics", qos=nh.reliable_qos(100),
                        keep=lambda m: [{kv.key: kv.value for kv in s.values} for s in m.status
                                        if s.hardware_id == f"{NS}/bfp_force_node"])
    node = module_starter.node(scenes["bfp_pull"], "--record", str(bag), namespace=NS)
    peer.wait_matched(subscriptions=[est, ev, diag])
    nh.probe(peer, NS, [est])
    peer.destroy(est)  # the node's own counters say it took every sample
    p = module_starter.instrument(*RUN, "--params", scenes["bfp_pull"],
                                  "--truth", truth_file, namespace=NS)
    out, err = p.communicate(timeout=150)
    assert p.returncode == 0, f"fake instrument: rc {p.returncode}\n{out}\n{err}\nnode:\n{node.output()}"
    summary = json.loads(out.strip().splitlines()[-1])
    truth = json.loads(truth_file.read_text())
    n = summary["piezo_total"]
    # The last cycle ends `event_separation` (0.1 s) after its rupture, well
    # before the run's trailing baseline ends.
    ev.wait_for(lambda xs: len(xs) >= len(truth), 60, f"{len(truth)} events")

    def summed(xs):
        return any(v.get("event_cycles") == str(len(truth)) and int(v["samples"]) >= n
                   for arr in xs for v in arr)

    diag.wait_for(summed, 20, "a diagnostics summary of every cycle and sample")
    time.sleep(0.3)  # a late duplicate would show
    rc = node.stop(signal.SIGINT, timeout=20)
    assert rc == 0, node.output()
    values = [v for arr in diag.snapshot() for v in arr if v.get("event_cycles") == str(len(truth))][-1]
    r = {"bag": bag, "truth": truth, "live": ev.snapshot(), "diag": values, "summary": summary,
         "bfp": binaries["bfp"]}
    for c in (ev, diag):
        peer.destroy(c)
    return r


def noise_force():
    """Tracking noise as a force: the local stiffness at f = 0 times 1 nm."""
    return 0.638e-3 * NOISE_M  # k_eq29 of the scene at 2.5 cmH2O: 0.638 pN/nm


def matched(run):
    """(truth, live event) pairs, matched by contact start."""
    live = sorted(run["live"], key=lambda e: e["contact_start"])
    pairs = []
    for t in run["truth"]:
        e = min(live, key=lambda e: abs(e["contact_start"] - t["contact_start"]))
        pairs.append((t, e))
    return pairs


@pytest.mark.timeout(240)
def test_the_run_has_what_the_issue_asks_for(run):
    t = run["truth"]
    assert len(t) >= 30
    kinds = {(c["kind"], c["loading_rate"]) for c in t}
    for rate in (1e-10, 3e-10, 1e-9):
        assert ("ramp", rate) in kinds and ("clamp", rate) in kinds, (rate, kinds)
    assert sum(1 for c in t if not c["bond"]) >= 8
    assert {c["clamp_force"] for c in t if c["kind"] == "clamp"} == {2e-11, 2.5e-11}


@pytest.mark.timeout(240)
def test_every_cycle_is_found_once_and_bonds_are_classified_right(run):
    live, truth = run["live"], run["truth"]
    assert len(live) == len(truth), [e["cycle"] for e in live]
    assert [e["cycle"] for e in live] == list(range(1, len(truth) + 1))
    sigma = noise_force()
    worst = {"start_ms": 0.0, "end_ms": 0.0}
    for t, e in matched(run):
        where = f"cycle {t['cycle']} ({t['kind']}, {t['loading_rate'] / PN:g} pN/s)"
        worst["start_ms"] = max(worst["start_ms"], abs(e["contact_start"] - t["contact_start"]) * 1e3)
        worst["end_ms"] = max(worst["end_ms"], abs(e["contact_end"] - t["contact_end"]) * 1e3)
        # Contact crossings: 3 ms plus six noise widths of the ramp.
        assert abs(e["contact_start"] - t["contact_start"]) <= 3e-3 + 6 * sigma / 2000e-12, where
        assert abs(e["contact_end"] - t["contact_end"]) <= 3e-3 + 6 * sigma / t["loading_rate"], where
        assert e["bond"] == t["bond"], where
        assert abs(e["compressive_force"] - t["compressive_force"]) <= 0.5 * PN, (where, e["compressive_force"])
        assert e["contact_radius"] == pytest.approx(0.75e-6, rel=1e-6), where
        assert e["noise"] == pytest.approx(sigma, rel=0.15), where
        if not t["bond"]:
            assert e["rupture_force"] is None and e["rupture_stamp"] is None, where
        else:
            assert (e["clamp_force"] is not None) == (t["kind"] == "clamp"), where
    print(f"\nworst contact crossings against the truth: {worst}")


@pytest.mark.timeout(240)
def test_rupture_forces_loading_rates_and_lifetimes_against_the_truth(run):
    worst = {"rupture_pN": 0.0, "rate_rel": 0.0, "lifetime_rel": 0.0, "clamp_pN": 0.0}
    for t, e in matched(run):
        if not t["bond"]:
            continue
        where = f"cycle {t['cycle']} ({t['kind']}, {t['loading_rate'] / PN:g} pN/s)"
        assert e["rupture_stamp"] == pytest.approx(t["rupture_stamp_ns"] / 1e9, abs=1.5e-3), where
        df = abs(e["rupture_force"] - t["rupture_force"])
        assert df <= 3 * PN, (where, e["rupture_force"], t["rupture_force"])
        rate = abs(e["loading_rate"] / t["loading_rate"] - 1)
        assert rate <= 0.10, (where, e["loading_rate"], t["loading_rate"])
        worst["rupture_pN"] = max(worst["rupture_pN"], df / PN)
        worst["rate_rel"] = max(worst["rate_rel"], rate)
        if t["kind"] == "clamp":
            life = abs(e["lifetime"] / t["lifetime"] - 1)
            assert life <= 0.10, (where, e["lifetime"], t["lifetime"])
            dc = abs(e["clamp_force"] - t["clamp_force"])
            assert dc <= 1 * PN, (where, e["clamp_force"])
            worst["lifetime_rel"] = max(worst["lifetime_rel"], life)
            worst["clamp_pN"] = max(worst["clamp_pN"], dc / PN)
    print(f"\nworst against the truth over {len(run['truth'])} cycles: {worst}")


def analyze_events(run, *extra):
    """The rows of `bfp analyze --events --json`, each without its last key,
    `min_lifetime` (not a message field: the recording's
    event_clamp_min_duration, checked here to be the node's 0.02 s)."""
    r = subprocess.run([str(run["bfp"]), "analyze", str(run["bag"]), "--events", "--json", *map(str, extra)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    rows = json.loads(r.stdout)
    assert {row.pop("min_lifetime") for row in rows} == {0.02}, rows[:1]
    return rows, r.stderr


@pytest.mark.timeout(240)
def test_offline_events_from_the_recording_equal_the_live_ones(run):
    offline, err = analyze_events(run)
    assert offline == run["live"]
    n = len(run["live"])
    assert f"{n} of {n} recorded live events identical" in err, err


@pytest.mark.timeout(240)
def test_a_reanalysis_with_the_nodes_tier_gives_the_same_events(run):
    offline, _ = analyze_events(run, "--tier", "auto")
    assert offline == run["live"]


@pytest.mark.timeout(240)
def test_the_recording_holds_the_live_events(run):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(run["bag"], "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        recorded = [m for _, ch, _, m in reader.iter_decoded_messages(topics=[f"{NS}/contact_events"])]
    assert [event_record(m) for m in recorded] == run["live"]


def wilson(k, n, z=1.959963984540054):
    p = k / n
    den = 1 + z * z / n
    c = (p + z * z / (2 * n)) / den
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, c - h), min(1.0, c + h)


@pytest.mark.timeout(240)
def test_diagnostics_summarise_the_cycles(run):
    v, live = run["diag"], run["live"]
    bonds = sum(1 for e in live if e["bond"])
    assert int(v["event_cycles"]) == len(live) and int(v["event_bonds"]) == bonds
    assert float(v["adhesion_frequency"]) == pytest.approx(bonds / len(live), rel=1e-12)
    lo, hi = wilson(bonds, len(live))
    assert float(v["adhesion_frequency_wilson95_low"]) == pytest.approx(lo, rel=1e-9)
    assert float(v["adhesion_frequency_wilson95_high"]) == pytest.approx(hi, rel=1e-9)
    ruptures = [e["rupture_force"] for e in live if e["rupture_force"] is not None]
    assert float(v["median_rupture_force"]) == pytest.approx(statistics.median(ruptures), rel=1e-12)
    assert int(v["event_clamps"]) == sum(1 for e in live if e["clamp_force"] is not None)


EVENT_PARAMS = {"event_contact_threshold": 5.0, "event_bond_threshold": 5.0, "event_clamp_threshold": 8.0,
                "event_baseline_duration": 0.2, "event_min_contact": 0.005, "event_min_bond": 0.002,
                "event_separation": 0.1, "event_rupture_time": 0.003, "event_clamp_min_duration": 0.02}


@pytest.mark.timeout(120)
def test_the_detectors_parameters_are_declared_validated_and_set(run, start_node, peer, scenes):
    from test_node_parameters import Params

    start_node(scenes["bfp_pull"], namespace="/evp")
    params = Params(peer, "/evp/bfp_force_node")
    names = params.list()
    assert set(EVENT_PARAMS) <= set(names), names
    assert params.get(*EVENT_PARAMS) == EVENT_PARAMS
    # Refused with the reason, nothing changes.
    for name, bad in (("event_separation", 0.0), ("event_bond_threshold", -1.0), ("event_min_bond", math.nan)):
        ((ok, reason),) = params.set(**{name: bad})
        assert not ok and name in reason, (name, reason)
    assert params.get(*EVENT_PARAMS) == EVENT_PARAMS
    ((ok, reason),) = params.set(event_bond_threshold=6.0)
    assert ok, reason
    assert params.get("event_bond_threshold") == {"event_bond_threshold": 6.0}
