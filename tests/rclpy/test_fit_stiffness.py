"""`bfp fit-stiffness` on a recording of the node (issue 18), the whole way:
the fake instrument's cantilever mode pushes a cell against a cantilever of
known stiffness (nine approach/retract cycles, three suctions, the
deflection from the exact model as a second joint of piezo/position, 0.3 nm
of noise), the node records its inputs with --record, and the fit of the
recording finds k, the nine curves, their suctions and contact points."""
import json
import signal
import subprocess

import pytest

import node_harness as nh

DOMAIN = 218
NS = "/fig4"
K = 5.3e-3  # the truth; the scene's series_stiffness (7.1e-3) is only the fit's start
PRESSURES = (150.0, 245.16625, 400.0)


@pytest.mark.timeout(400)
def test_the_fit_of_a_recording_finds_k_and_every_contact_point(start_node, start_instrument, binaries, tmp_path):
    scene = nh.write_params(tmp_path / "cantilever.yaml", "push_cantilever", piezo_joint="piezo")
    bag = tmp_path / "fig4.mcap"
    truth_file = tmp_path / "truth.json"
    node = start_node(scene, "--record", str(bag), namespace=NS)
    p = start_instrument(
        "--wave", "cantilever", "--params", scene, "--stiffness", K,
        "--rate", 1000, "--speed", 2, "--pressure-steps", ",".join(map(repr, PRESSURES)),
        "--deflection-noise", 0.3e-9, "--truth", truth_file, "--wait-subscribers", 1, "--linger", 2,
        "--quiet", namespace=NS)
    out, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    published = json.loads(out.strip().splitlines()[-1])
    assert node.stop(signal.SIGINT, timeout=20) == 0, node.output()
    truth = json.loads(truth_file.read_text())

    r = subprocess.run([str(binaries["bfp"]), "fit-stiffness", str(bag), "--params", str(scene), "--json"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    fit = json.loads(r.stdout)
    k = fit["series_stiffness"]
    lo, hi = fit["series_stiffness_ci95"]
    print(f"published {published['piezo']} samples; k = {k:e} N/m, 95 % [{lo:e}, {hi:e}], truth {K:e}; "
          f"rms {fit['rms']:e} m over {fit['points']} points")
    assert abs(k / K - 1) < 0.02, fit
    assert lo < k < hi and hi - lo < 0.02 * K, fit
    assert abs(fit["rms"] / 0.3e-9 - 1) < 0.15, fit["rms"]
    # Nine approaches told apart by the piezo's reversals, in order, at their suctions.
    curves = fit["curves"]
    assert len(curves) == len(truth["cycles"]) == 9, [c["curve"] for c in curves]
    for c, t in zip(curves, truth["cycles"]):
        assert abs(c["pressure"] - t["pressure"]) < 1e-9 * t["pressure"], (c, t)
        assert abs(c["piezo_contact"] - t["piezo_contact"]) < 3e-9, (c, t)
        assert c["contact_points"] > 100, c
    assert fit["left_out"] == [], fit["left_out"]
