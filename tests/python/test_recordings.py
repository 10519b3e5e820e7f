"""Recordings, kinetics and the stiffness fit from Python against the CLI:
`read_recording` gives every recorded message (checked against the bag
read with the `mcap` packages and against `bfp analyze`'s counts),
`analyze` equals `bfp analyze --json` (and `--events --json`), `kinetics`
of a list of dicts and of a DataFrame equals `bfp kinetics --json` on the
same events, `fit_stiffness` equals `bfp fit-stiffness --json`."""
import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import bfp_force

ROOT = Path(__file__).resolve().parents[2]
SCENES = ROOT / "launch_config"
# The time an analysis took: not a result.
TIMES = ("seconds", "seconds_per_million_samples")


def without_times(d: dict) -> dict:
    return {k: v for k, v in d.items() if k not in TIMES}


def test_read_recording_has_every_message_as_arrays(recording):
    from mcap_ros2.reader import read_ros2_messages

    rec = bfp_force.read_recording(recording)
    want = {}
    for m in read_ros2_messages(str(recording)):
        want.setdefault(m.channel.topic, []).append(m)
    assert set(rec) == set(want)
    for topic, msgs in want.items():
        got = rec[topic]
        assert got["type"] == msgs[0].schema.name
        np.testing.assert_array_equal(got["log_time"], [m.log_time_ns for m in msgs])
    est = rec["/force/estimate"]
    ref = [m.ros_msg for m in want["/force/estimate"]]
    n = len(ref)
    for k in ("force", "deflection", "contact_radius", "error_bound", "force_error", "pressure"):
        assert est[k].dtype == np.float64 and len(est[k]) == n
        np.testing.assert_array_equal(est[k], [getattr(m, k) for m in ref])
    np.testing.assert_array_equal(est["valid"], [m.valid for m in ref])
    np.testing.assert_array_equal(est["stamp"], [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in ref])
    codes = {0: "OK", 1: "PAST_FORCE_MAXIMUM", 2: "TIER_FALLBACK", 3: "NO_PRESSURE_YET", 4: "NO_SOLUTION",
             5: "BAD_INPUT"}
    assert list(est["status"]) == [codes[m.status] for m in ref]
    assert "NO_SOLUTION" in set(est["status"])  # the sample past the pull end
    assert list(est["tier"][:3]) == ["exact"] * 3
    piezo = rec["/piezo/position"]
    assert piezo["position"].shape == (len(want["/piezo/position"]), 1)
    assert (piezo["name"] == "piezo").all()
    np.testing.assert_array_equal(rec["/pipette/pressure"]["fluid_pressure"],
                                  [m.ros_msg.fluid_pressure for m in want["/pipette/pressure"]])
    np.testing.assert_array_equal(rec["/force/wrench"]["wrench.force.z"],
                                  [m.ros_msg.wrench.force.z for m in want["/force/wrench"]])
    events = rec["/contact_events"]
    assert events["cycle"].dtype == np.int64 and len(events["cycle"]) >= 1
    assert events["bond"].dtype == np.bool_


def test_analyze_equals_bfp_analyze(cli, recording):
    want = cli.json("analyze", recording)
    got = bfp_force.analyze(recording)
    assert without_times(got) == without_times(want)
    assert got["samples"] > 5000 and got["valid"] == got["samples"] - 1
    for tier in ("table", "auto"):
        assert without_times(bfp_force.analyze(recording, tier=tier)) == without_times(
            cli.json("analyze", recording, "--tier", tier))
    # The events: from the recorded estimates, and from a re-analysis.
    assert bfp_force.analyze(recording, events=True) == cli.json("analyze", recording, "--events")
    assert bfp_force.analyze(recording, tier="exact", events=True) == cli.json(
        "analyze", recording, "--events", "--tier", "exact")
    with pytest.raises(ValueError) as e:
        bfp_force.analyze(recording.parent / "missing.mcap")
    assert str(e.value) == cli.error("analyze", recording.parent / "missing.mcap")
    not_mcap = recording.parent / "not.mcap"
    not_mcap.write_text("no")
    with pytest.raises(ValueError, match="no MCAP magic"):
        bfp_force.analyze(not_mcap)
    with pytest.raises(ValueError, match="no MCAP magic"):
        bfp_force.read_recording(not_mcap)


def test_the_recorded_scene(recording):
    scene = bfp_force.Scene.from_recording(recording)
    # `bfp analyze -o` stores the scene it analysed with: its tier exact.
    assert scene.to_dict() == bfp_force.Scene.from_params_file(SCENES / "bfp_pull.yaml", tier="exact").to_dict()


def test_a_recordings_forces_as_a_dataframe(recording):
    pd = pytest.importorskip("pandas")
    est = bfp_force.read_recording(recording)["/force/estimate"]
    df = pd.DataFrame({k: v for k, v in est.items() if k != "type"})
    assert len(df) == len(est["force"]) and df["force"][df["valid"]].notna().all()
    assert df["force"][~df["valid"]].isna().all()
    assert (df["status"] == "NO_SOLUTION").sum() == 1 and (df["tier"] == "exact").all()


def synthetic_events(tmp_path: Path, cycles=400, seed=2) -> Path:
    out = tmp_path / "events.csv"
    text = subprocess.run([sys.executable, str(ROOT / "scripts" / "synthetic-events.py"), "--cycles", str(cycles),
                           "--seed", str(seed)], capture_output=True, text=True, check=True).stdout
    out.write_text(text)
    return out


def rows_of(path: Path):
    """The CSV's events as dicts: numbers as floats, empty as NaN, bond as bool."""
    rows = []
    with open(path) as f:
        for r in csv.DictReader(f):
            row = {}
            for k, v in r.items():
                if k == "bond":
                    row[k] = v == "true"
                else:
                    row[k] = float(v) if v != "" else math.nan
            rows.append(row)
    return rows


def report_only(cli_json: dict) -> dict:
    """`bfp kinetics --json` less what only a file has (its inputs, the
    excluded events' cycle and recording)."""
    d = {k: v for k, v in cli_json.items() if k not in ("inputs", "skipped")}
    d["excluded"] = [{k: v for k, v in x.items() if k not in ("cycle", "recording")} for x in d["excluded"]]
    return d


def test_kinetics_of_dicts_and_a_dataframe_equals_bfp_kinetics(cli, tmp_path):
    path = synthetic_events(tmp_path)
    rows = rows_of(path)
    want = report_only(cli.json("kinetics", path))
    got = bfp_force.kinetics(rows)
    assert got == want
    assert got["dfs"] and got["events"] == len(rows)
    # None for a missing value reads as NaN does.
    assert bfp_force.kinetics([{k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in r.items()}
                               for r in rows]) == want
    assert bfp_force.kinetics(rows, temperature=310.0, min_lifetime=0.05) == report_only(
        cli.json("kinetics", path, "--temperature", 310.0, "--min-lifetime", 0.05))
    pd = pytest.importorskip("pandas")
    df = pd.DataFrame(rows)
    assert bfp_force.kinetics(df) == want
    # numpy scalars (a bool column's np.bool_, float64) read as Python's do.
    numpy_rows = [{k: (np.bool_(v) if isinstance(v, bool) else np.float64(v)) for k, v in r.items()} for r in rows]
    assert bfp_force.kinetics(numpy_rows) == want


def test_kinetics_of_a_recordings_events(cli, recording, tmp_path):
    events = bfp_force.analyze(recording, events=True)
    f = tmp_path / "events.json"
    f.write_text(json.dumps(events))
    assert bfp_force.kinetics(events) == report_only(cli.json("kinetics", f))


def test_kinetics_refuses_what_the_cli_refuses(cli, tmp_path):
    bad = [{"bond": "maybe", "rupture_force": 1e-11, "loading_rate": 1e-10, "lifetime": math.nan,
            "contact_duration": 0.1, "contact_radius": 5e-7}]
    f = tmp_path / "events.json"
    f.write_text(json.dumps([dict(bad[0], lifetime=None)]))
    line = cli.error("kinetics", f)
    with pytest.raises(ValueError) as e:
        bfp_force.kinetics(bad)
    assert str(e.value) == line.replace(str(f), "events")
    with pytest.raises(ValueError, match="list of dicts or a pandas DataFrame"):
        bfp_force.kinetics([1, 2])


def test_fit_stiffness_equals_bfp_fit_stiffness(cli, tmp_path):
    import fake_instrument as fi

    scene = SCENES / "push_cantilever.yaml"
    cfg = fi.CantileverSettings(pressures=(150.0, 245.16625), cycles_per_pressure=1, rate=400.0, seed=4)
    z, d, pr, cyc, _truth = fi.cantilever_run(cfg, str(scene))
    data = tmp_path / "pushes.csv"
    fi.write_cantilever_csv(str(data), z, d, pr, cyc)
    want = cli.json("fit-stiffness", data, "--params", scene, "--sigma", "pipette_radius=5e-08")
    got = bfp_force.fit_stiffness(data, params=scene, sigmas={"pipette_radius": 5e-8})
    assert got == want
    assert got["series_stiffness_ci95"][0] < cfg.stiffness < got["series_stiffness_ci95"][1]
    assert bfp_force.fit_stiffness([data], params=scene, beam_length=2e-4, contact_distance=1.8e-4) == cli.json(
        "fit-stiffness", data, "--params", scene, "--beam-length", 2e-4, "--contact-distance", 1.8e-4)
    with pytest.raises(ValueError) as e:
        bfp_force.fit_stiffness(data)
    assert str(e.value) == cli.error("fit-stiffness", data)
