"""`Scene.forces`: many deflections at once, as the node answers piezo
samples. Each tier's numbers equal `bfp solve --deflection X --tier T
--json`'s (to the last bit where the sample is answered by the same
tier from the same start: the table and linear tiers always, the exact
tier for a sample solved cold); arrays of 0, 1 and 10^6 samples; NaN and
infinite inputs and a deflection past the pull end come back NaN with
`valid` False and the status the node publishes (ForceEstimate.msg's
names), never an exception; threads calling it at once get what one
thread gets."""
import math
import re
import threading
from pathlib import Path

import numpy as np
import pytest

import bfp_force

ROOT = Path(__file__).resolve().parents[2]
KEYS = ("force", "deflection", "contact_radius", "stiffness", "tension", "curvature_radius",
        "projection_length", "error_bound", "force_error", "force_uncertainty")
SIGMAS = dict(pipette_radius_sigma=1.0e-7, cell_radius_sigma=1.0e-7, pressure_sigma=2.0)


def msg_statuses():
    """The status constants of ForceEstimate.msg: number -> name."""
    text = (ROOT / "msg" / "bfp_interfaces" / "msg" / "ForceEstimate.msg").read_text()
    return {int(n): name for name, n in re.findall(r"^uint8 ([A-Z_]+)=(\d+)", text, re.M)}


def as_wire(d: dict, i: int) -> dict:
    """Sample i of a forces() result as `bfp solve --json` spells it."""
    out = {k: float(d[k][i]) for k in KEYS}
    bound = out["error_bound"]
    out["error_bound"] = "inf" if math.isinf(bound) else bound
    u = out["force_uncertainty"]
    out["force_uncertainty"] = None if math.isnan(u) else u
    out["status"] = str(d["status"][i])
    out["tier"] = str(d["tier"][i])
    return out


def same_as_cli(cli, path, d, xs, tier):
    for i, x in enumerate(xs):
        want = cli.json("solve", "--params", path, f"--deflection={float(x)!r}", "--tier", tier)
        got = as_wire(d, i)
        assert got == {k: want[k] for k in got}, (tier, x)
        assert bool(d["valid"][i])


@pytest.mark.parametrize("tier", ["linear", "table", "auto"])
def test_each_tier_equals_bfp_solve_to_the_last_bit(cli, params_file, tier):
    keys = dict(SIGMAS)
    path = params_file(**keys)
    xs = np.array([-4e-7, -1.3e-7, 0.0, 2.2e-8, 3.1e-7, 1.1e-6, 1.9e-6])
    d = bfp_force.Scene(**keys).forces(xs, tier=tier)
    same_as_cli(cli, path, d, xs, tier)


def test_the_exact_tier_cold_is_bit_equal_and_warm_within_its_bound(cli, params_file):
    path = params_file()
    scene = bfp_force.Scene()
    xs = [-2e-7, 4e-7, 1.5e-6]
    for x in xs:  # one sample a call: solved cold, as the CLI solves it
        same_as_cli(cli, path, scene.forces([x], tier="exact"), [x], "exact")
    d = scene.forces(xs, tier="exact")  # warm-started from the sample before, as the node does
    for i, x in enumerate(xs):
        want = cli.json("solve", "--params", path, f"--deflection={x!r}", "--tier", "exact")
        assert abs(d["force"][i] - want["force"]) <= d["force_error"][i] + want["force_error"]
        assert d["status"][i] == want["status"] and d["tier"][i] == "exact"


def test_a_series_spring_and_a_pressure_move_as_the_cli(cli, params_file):
    keys = dict(contact="free", contact_radius=0.0, area_modulus=0.2, series_stiffness=7.1e-3)
    path = params_file(**keys)
    xs = [-8e-7, -3e-7, -1e-8]
    for tier in ("table", "linear"):
        d = bfp_force.Scene(**keys).forces(xs, tier=tier, pressure=300.0)
        for i, x in enumerate(xs):
            want = cli.json("solve", "--params", path, f"--deflection={x!r}", "--tier", tier, "--pressure=300.0")
            assert as_wire(d, i) == {k: want[k] for k in as_wire(d, i)}


def test_arrays_of_every_size(cli, params_file):
    scene = bfp_force.Scene()
    empty = scene.forces([], tier="table")
    assert set(empty) == set(KEYS) | {"valid", "status", "tier"}
    assert all(len(v) == 0 for v in empty.values())
    assert empty["valid"].dtype == np.bool_ and empty["force"].dtype == np.float64
    one = scene.forces(np.array([1e-7]), tier="table")
    assert all(len(v) == 1 for v in one.values())
    same_as_cli(cli, params_file(), one, [1e-7], "table")
    n = 1_000_000
    xs = np.linspace(-4e-7, 2.0e-6, n)
    big = scene.forces(xs, tier="table")
    assert all(len(v) == n for v in big.values())
    assert big["valid"].all() and (big["tier"] == "table").all()
    assert big["status"].dtype == object and set(np.unique(big["status"])) <= {"OK", "PAST_FORCE_MAXIMUM"}
    # Table lookups carry no state: any sample of the million equals itself
    # alone, and so the CLI's answer.
    picks = [0, 1, 123_457, 500_000, 999_999]
    alone = scene.forces(xs[picks], tier="table")
    for k in KEYS:
        np.testing.assert_array_equal(big[k][picks], alone[k])
    same_as_cli(cli, params_file(), alone, xs[picks], "table")
    # A list, ints and a float32 array are taken as float64.
    assert scene.forces([0], tier="table")["force"][0] == 0.0
    np.testing.assert_array_equal(scene.forces(np.float32([1e-7]), tier="linear")["force"],
                                  scene.forces([float(np.float32(1e-7))], tier="linear")["force"])
    with pytest.raises(ValueError, match="one-dimensional"):
        scene.forces(np.zeros((2, 2)))


@pytest.mark.parametrize("tier", ["linear", "table", "exact", "auto"])
def test_bad_and_past_limit_samples_are_invalid_not_exceptions(cli, params_file, tier):
    names = msg_statuses()
    path = params_file()
    xs = [1e-7, math.nan, math.inf, -math.inf, 5e-6, 2e-7]
    d = bfp_force.Scene().forces(xs, tier=tier)
    assert list(d["valid"]) == [True, False, False, False, False, True]
    assert list(d["status"]) == [names[0], names[5], names[5], names[5], names[4], names[0]]
    assert list(d["status"]) == ["OK", "BAD_INPUT", "BAD_INPUT", "BAD_INPUT", "NO_SOLUTION", "OK"]
    for k in KEYS:
        assert np.isnan(d[k][1:5]).all(), k
        assert np.isfinite(d[k][[0, 5]]).all() or k == "force_uncertainty"
    # The CLI refuses those samples with its message (and a Scene.solve too).
    for x in xs[1:5]:
        line = cli.error("solve", "--params", path, f"--deflection={x!r}", "--tier", tier)
        with pytest.raises(ValueError) as e:
            bfp_force.Scene().solve(deflection=x, tier=tier)
        assert str(e.value) == line


def test_past_the_force_maximum_is_valid_and_says_so(cli, params_file):
    path = params_file()
    limits = cli.json("stiffness", "--params", path)
    top = cli.json("solve", "--params", path, f"--force={limits['force_maximum']!r}")["deflection"]
    x = top + 2e-8  # beyond the maximum, before the pull end: df/dD < 0
    want = cli.json("solve", "--params", path, f"--deflection={x!r}", "--tier", "exact")
    assert want["status"] == "PAST_FORCE_MAXIMUM"
    d = bfp_force.Scene().forces([x], tier="exact")
    assert bool(d["valid"][0]) and d["status"][0] == "PAST_FORCE_MAXIMUM" and d["stiffness"][0] < 0
    assert as_wire(d, 0) == {k: want[k] for k in as_wire(d, 0)}


def test_threads_calling_forces_at_once_get_one_threads_answers():
    scene = bfp_force.Scene(**SIGMAS)
    inputs = [np.linspace(-3e-7, 1.8e-6, 200_000) + 1e-9 * k for k in range(4)]
    want = [scene.forces(x, tier=t) for x, t in zip(inputs, ["table", "auto", "table", "linear"])]
    got = [None] * 4
    start = threading.Barrier(4)

    def work(k, tier):
        start.wait()
        got[k] = scene.forces(inputs[k], tier=tier)

    threads = [threading.Thread(target=work, args=(k, t)) for k, t in enumerate(["table", "auto", "table", "linear"])]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for w, g in zip(want, got):
        for k in w:
            np.testing.assert_array_equal(w[k], g[k])
    # A fresh scene built while others run answers the same as well.
    np.testing.assert_array_equal(bfp_force.Scene(**SIGMAS).forces(inputs[0], tier="table")["force"],
                                  want[0]["force"])


def test_a_bad_tier_or_pressure_raises(cli, params_file):
    scene = bfp_force.Scene()
    with pytest.raises(ValueError, match="tier"):
        scene.forces([1e-7], tier="fast")
    with pytest.raises(ValueError) as e:
        scene.forces([1e-7], pressure=-1.0)
    assert str(e.value) == cli.error("stiffness", "--params", params_file(), "--pressure=-1.0")
