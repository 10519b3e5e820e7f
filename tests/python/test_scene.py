"""`bfp_force.Scene` against the `bfp` CLI: the keys of a params file (the
paper's example cell by default), the CLI's one-line refusals as
ValueError, and `solve`, `monte_carlo`, `stiffness` and `curve` equal to
`bfp solve`, `stiffness` and `curve --json` (to the last bit: the same Rust
code, the same tier)."""
import math

import pytest

import bfp_force

PULL = dict(contact="fixed", pipette_radius=1.25e-6, cell_radius=3.0e-6, contact_radius=0.75e-6,
            projection_length=4.0e-6, pressure=245.16625)
# The cantilever push of the paper's Fig. 4: free contact, K_A, a series spring.
PUSH = dict(contact="free", pipette_radius=1.25e-6, cell_radius=3.0e-6, contact_radius=0.0,
            projection_length=4.0e-6, pressure=245.16625, area_modulus=0.2, series_stiffness=7.1e-3)
SIGMAS = dict(pipette_radius_sigma=1.0e-7, cell_radius_sigma=1.0e-7, contact_radius_sigma=1.0e-7,
              projection_length_sigma=2.0e-7, pressure_sigma=2.0, piezo_zero_sigma=5.0e-9)


def test_the_default_scene_is_the_papers_example_cell(cli):
    keys = bfp_force.Scene().to_dict()
    assert {k: keys[k] for k in PULL} == dict(PULL, pressure=2.5 * 98.0665)
    assert bfp_force.Scene().stiffness() == cli.json("stiffness")
    assert bfp_force.Scene().solve(deflection=1e-7) == cli.json("solve", "--deflection=1e-7", "--tier", "exact")


@pytest.mark.parametrize("keys", [PULL, PUSH, dict(PULL, **SIGMAS), dict(PUSH, adhesion_energy=0.0, tier="table")])
def test_keys_and_a_params_file_give_the_clis_answers(cli, params_file, keys):
    path = params_file(**keys)
    for scene in (bfp_force.Scene(**keys), bfp_force.Scene.from_params_file(path)):
        assert scene.stiffness() == cli.json("stiffness", "--params", path)
        assert scene.stiffness(pressure=300.0) == cli.json("stiffness", "--params", path, "--pressure=300.0")
        f = -3e-11
        assert scene.solve(force=f) == cli.json("solve", "--params", path, f"--force={f!r}")
        for tier in ("linear", "table", "exact", "auto"):
            for x in (-1.5e-7, 1e-8):
                if keys["contact"] == "free" and x > 0:
                    continue
                got = scene.solve(deflection=x, tier=tier)
                assert got == cli.json("solve", "--params", path, f"--deflection={x!r}", "--tier", tier), (tier, x)
                assert got["tier"] in (tier, "exact", "table", "linear")
        got = scene.solve(deflection=-1e-7, tier="exact", pressure=200.0)
        assert got == cli.json("solve", "--params", path, "--deflection=-1e-07", "--tier", "exact", "--pressure=200.0")
        # tier=None: the scene's own `tier`, as the CLI without --tier.
        assert scene.solve(deflection=-1e-7, tier=None) == cli.json("solve", "--params", path, "--deflection=-1e-07")


def test_the_uncertainty_is_included_when_sigmas_are_set(cli, params_file):
    keys = dict(PULL, **SIGMAS)
    got = bfp_force.Scene(**keys).solve(deflection=5e-7)
    assert got == cli.json("solve", "--params", params_file(**keys), "--deflection=5e-07", "--tier", "exact")
    assert got["force_uncertainty"] > 0 and set(got["uncertainty_budget"]) >= {"pipette_radius", "pressure"}
    assert bfp_force.Scene(**PULL).solve(deflection=5e-7)["force_uncertainty"] is None
    assert bfp_force.Scene(**keys).stiffness()["k_eq29_uncertainty"] > 0


def test_monte_carlo_is_bfp_solve_monte_carlo(cli, params_file):
    keys = dict(PULL, **SIGMAS)
    path = params_file(**keys)
    got = bfp_force.Scene(**keys).monte_carlo(4e-7, 40, seed=7)
    assert got == cli.json("solve", "--params", path, "--deflection=4e-07", "--tier", "exact",
                           "--monte-carlo", 40, "--seed", 7)
    assert got["mc_draws"] == 40
    # Without sigmas there is nothing to draw: the CLI's refusal.
    with pytest.raises(ValueError) as e:
        bfp_force.Scene(**PULL).monte_carlo(4e-7, 10)
    assert str(e.value) == cli.error("solve", "--params", params_file(**PULL), "--deflection=4e-07",
                                     "--monte-carlo", 10)


def test_curve_is_bfp_curve(cli, params_file):
    path = params_file(**PULL)
    scene = bfp_force.Scene(**PULL)
    assert scene.curve() == cli.json("curve", "--params", path)
    assert scene.curve(points=7) == cli.json("curve", "--params", path, "--points", 7)
    assert scene.curve(force_from=-2e-10, force_to=5e-10, points=11) == cli.json(
        "curve", "--params", path, "--from=-2e-10", "--to=5e-10", "--points", 11)
    assert scene.curve(deflection_to=-3e-7, points=9, pressure=300.0) == cli.json(
        "curve", "--params", path, "--deflection-to=-3e-07", "--points", 9, "--pressure=300.0")
    push = params_file(**PUSH)
    assert bfp_force.Scene(**PUSH).curve(points=13) == cli.json("curve", "--params", push, "--points", 13)
    with pytest.raises(ValueError, match="needs both force_from and force_to"):
        scene.curve(force_from=1e-11)


def test_bad_keys_and_values_raise_the_clis_line(cli, params_file):
    cases = [
        dict(pipette_radius=1e-5),           # larger than the cell
        dict(contact="glued"),               # not a contact kind
        dict(no_such_key=1.0),               # unknown
        dict(pressure=-3.0),                 # a negative suction
        dict(contact=3),                     # a number for a string key
        dict(cell_radius="big"),             # a string for a number
        dict(adhesion_energy=1e-4),          # adhesion needs a free contact
        dict(pipette_radius_sigma=-1e-7),    # a negative sigma
        dict(tier="fast"),
    ]
    for keys in cases:
        path = params_file(**keys)
        line = cli.error("stiffness", "--params", path)
        with pytest.raises(ValueError) as e:
            bfp_force.Scene.from_params_file(path)
        assert str(e.value) == line, keys
        with pytest.raises(ValueError) as e:
            bfp_force.Scene(**keys)
        # Without the file's name, the same words; one line naming the key.
        assert line.endswith(str(e.value)), (keys, line, str(e.value))
        assert list(keys)[0] in str(e.value) and "\n" not in str(e.value)
    with pytest.raises(ValueError) as e:
        bfp_force.Scene.from_params_file("/no/such/file.yaml")
    assert str(e.value) == cli.error("stiffness", "--params", "/no/such/file.yaml")
    with pytest.raises(ValueError, match="parameter cell_radius = \\[1.0\\]: must be a number or a string"):
        bfp_force.Scene(cell_radius=[1.0])


def test_a_bad_pressure_tier_or_deflection_raises_the_clis_line(cli, params_file):
    path = params_file(**PULL)
    scene = bfp_force.Scene(**PULL)
    with pytest.raises(ValueError) as e:
        scene.stiffness(pressure=-5.0)
    assert str(e.value) == cli.error("stiffness", "--params", path, "--pressure=-5.0")
    # Past the pull end there is no state: the CLI's message, a ValueError.
    with pytest.raises(ValueError) as e:
        scene.solve(deflection=5e-6)
    assert str(e.value) == cli.error("solve", "--params", path, "--deflection=5e-06", "--tier", "exact")
    for x in (math.nan, math.inf, -math.inf):
        with pytest.raises(ValueError) as e:
            scene.solve(deflection=x, tier="table")
        assert str(e.value) == cli.error("solve", "--params", path, f"--deflection={x!r}", "--tier", "table")
    with pytest.raises(ValueError) as e:
        scene.solve(force=1e-11, tier="table")
    assert str(e.value) == cli.error("solve", "--params", path, "--force=1e-11", "--tier", "table")
    with pytest.raises(ValueError) as e:
        scene.solve(force=2e-9)  # beyond the force maximum
    assert str(e.value) == cli.error("solve", "--params", path, "--force=2e-09")
    with pytest.raises(ValueError) as e:
        scene.solve(force=1e-11, deflection=1e-7)
    assert "exactly one of --force and --deflection" in str(e.value)
    with pytest.raises(ValueError, match="tier"):
        scene.solve(deflection=1e-7, tier="fast")


def test_replace_from_params_file_keys_and_yaml(params_file):
    path = params_file(**PULL)
    a = bfp_force.Scene.from_params_file(path, series_stiffness=5e-3)
    b = bfp_force.Scene(**PULL).replace(series_stiffness=5e-3)
    assert a.to_dict() == b.to_dict() and a.to_dict()["series_stiffness"] == 5e-3
    assert a.solve(force=1e-11) == b.solve(force=1e-11)
    # The YAML written back reads as the same scene (the CLI's and node's format).
    again = params_file()
    again.write_text(a.to_yaml())
    assert bfp_force.Scene.from_params_file(again).to_dict() == a.to_dict()
    assert "Scene(contact=\"fixed\"" in repr(a)
