"""The Rust message layouts (src/ros/msgs.rs) against real rclpy with the
generated bfp_interfaces package: a ForceEstimate published by ros2-client is
received field for field by rclpy, and a FluidPressure published by rclpy is
received by ros2-client. Runs inside scripts/netns-run.sh (loopback only).

Needs the venv from scripts/setup-ros.sh (this test runs in it) and cargo;
the Rust side is `tests/rclpy/ros_interop.rs` (cargo example `ros_interop`), built here in release mode unless
BFP_INTEROP_BIN names a built binary.
"""
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOMAIN = 171


@pytest.fixture(scope="module")
def interop_bin():
    given = os.environ.get("BFP_INTEROP_BIN")
    if given:
        return Path(given)
    subprocess.run(
        ["cargo", "build", "--release", "--quiet", "--example", "ros_interop"],
        cwd=ROOT, check=True, timeout=1800,
    )
    return ROOT / "target" / "release" / "examples" / "ros_interop"


def lines(path):
    return [json.loads(l) for l in path.read_text().splitlines() if l.strip()]


def test_force_estimate_and_fluid_pressure_cross_between_rust_and_rclpy(interop_bin, tmp_path):
    py_out, rs_out = tmp_path / "py.jsonl", tmp_path / "rs.jsonl"
    script = (
        '"$PY" "$PEER" 5 3 25 > "$PY_OUT" 2> "$PY_OUT.err" & pid=$!; '
        '"$RS" 5 3 25 > "$RS_OUT" 2> "$RS_OUT.err"; rs=$?; wait $pid; py=$?; '
        'echo "rust=$rs python=$py"; [ $rs = 0 ] && [ $py = 0 ]'
    )
    env = dict(os.environ, PY=sys.executable, PEER=str(ROOT / "tests/rclpy/interop_peer.py"),
               RS=str(interop_bin), PY_OUT=str(py_out), RS_OUT=str(rs_out))
    r = subprocess.run([str(ROOT / "scripts/netns-run.sh"), "--domain", str(DOMAIN), "bash", "-c", script],
                       env=env, capture_output=True, text=True, timeout=90)
    detail = r.stdout + r.stderr + Path(f"{py_out}.err").read_text()[-2000:] + Path(f"{rs_out}.err").read_text()[-2000:]
    assert r.returncode == 0, detail

    # rclpy -> Rust: FluidPressure, every field, no gap after the first one.
    pressures = lines(rs_out)
    assert len(pressures) >= 5, detail
    for m in pressures:
        i = m["sec"] - 2000
        assert i >= 0
        assert (m["nanosec"], m["frame_id"]) == (11, "pipette")
        assert m["fluid_pressure"] == 1000.0 + i
        assert m["variance"] == 0.5 * i
    seq = [m["sec"] for m in pressures]
    assert seq == list(range(seq[0], seq[0] + len(seq))), seq

    # Rust -> rclpy: ForceEstimate with the generated type, every field.
    out = lines(py_out)
    graph = [m for m in out if "graph" in m]
    assert graph and graph[-1]["graph"] == ["bfp_interfaces/msg/ForceEstimate"]
    est = [m for m in out if "graph" not in m]
    assert len(est) >= 5, detail
    for m in est:
        i = m["sec"] - 1000
        assert (m["nanosec"], m["frame_id"]) == (7, "cell")
        assert m["deflection"] == 1.0e-7 * i
        assert m["force"] == 2.0e-12 * i
        assert (m["contact_radius"], m["stiffness"], m["tension"]) == (7.5e-7, 2.0e-4, 5.0e-5)
        assert (m["curvature_radius"], m["projection_length"]) == (3.0e-6, 4.0e-6)
        assert (m["pressure"], m["tier"], m["error_bound"]) == (245.16625, "exact", 1.0e-6)
        assert m["force_error"] == 2.0e-18 * i
        if i % 3 == 0:
            assert math.isnan(m["force_uncertainty"]), m
        else:
            assert m["force_uncertainty"] == 3.0e-14 * i
        assert m["valid"] == (i % 2 == 0)
        assert m["status"] == i % 6
        assert m["message"] == f"sample {i}"
    seq = [m["sec"] for m in est]
    assert seq == list(range(seq[0], seq[0] + len(seq))), seq


def message_class(type_name):
    """'pkg/msg/Type' or 'pkg/srv/Type_Request' -> the generated class."""
    import importlib
    pkg, kind, name = type_name.split("/")
    module = importlib.import_module(f"{pkg}.{kind}")
    if kind == "srv":
        base, part = name.rsplit("_", 1)
        return getattr(getattr(module, base), part)
    return getattr(module, name)


def as_plain(value):
    if hasattr(value, "get_fields_and_field_types"):
        return {k: as_plain(getattr(value, k)) for k in value.get_fields_and_field_types()}
    if isinstance(value, bytes):  # a `byte` field
        assert len(value) == 1
        return value[0]
    if isinstance(value, str):
        return value
    try:
        return [as_plain(v) for v in value]
    except TypeError:
        return value


def test_rust_cdr_bytes_decode_and_reencode_identically_in_rclpy(interop_bin):
    from rclpy.serialization import deserialize_message, serialize_message

    out = subprocess.run([str(interop_bin), "cdr"], capture_output=True, text=True, check=True, timeout=60)
    samples = [json.loads(l) for l in out.stdout.splitlines()]
    assert len({s["type"] for s in samples}) == 15
    for s in samples:
        cls = message_class(s["type"])
        rust = bytes.fromhex(s["hex"])
        msg = deserialize_message(rust, cls)
        assert as_plain(msg) == s["value"], s["type"]
        py = serialize_message(msg)
        # Same layout: the same bytes except padding, which Fast CDR leaves
        # unzeroed (Rust writes zeros there); rclpy may append bytes (its size
        # estimate aligns empty float64 sequences: 8 garbage bytes on an empty
        # JointState); the same value decoded back.
        assert len(py) >= len(rust), (s["type"], py.hex(), s["hex"])
        diff = [i for i in range(len(rust)) if py[i] != rust[i]]
        assert all(rust[i] == 0 for i in diff), (s["type"], diff, py.hex(), s["hex"])
        assert as_plain(deserialize_message(py, cls)) == s["value"], s["type"]
