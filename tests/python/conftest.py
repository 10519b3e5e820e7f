"""Fixtures of the `bfp_force` Python package's tests: the `bfp` CLI they
compare every answer with (target/release/bfp, or BFP_BIN_DIR's; built
before the first test if missing), params files written here by hand (not
by the package), and recordings written with the `mcap` packages of the
venv from the fake instrument's BFP schedule, then re-analysed into a
whole recording by `bfp analyze -o`.

Run: `.venv/bin/python -m pytest tests/python -q -p no:cacheprovider`
(after `scripts/setup-python.sh`, which installs the package into .venv).
"""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCENES = ROOT / "launch_config"
sys.path.insert(0, str(ROOT / "tests" / "rclpy"))  # fake_instrument: the BFP schedule, the cantilever run


def bfp_binary() -> Path:
    given = os.environ.get("BFP_BIN_DIR")
    return Path(given) / "bfp" if given else ROOT / "target" / "release" / "bfp"


def pytest_sessionstart(session):
    # The CLI these tests compare against, built outside every test.
    if not bfp_binary().exists() and not os.environ.get("BFP_BIN_DIR"):
        subprocess.run(["cargo", "build", "--release", "--quiet", "--bin", "bfp"], cwd=ROOT, check=True)


class Cli:
    """`bfp ARGS...`: the parsed JSON of a success, or (exit code, the
    stderr line without `bfp: `) of a failure."""

    def __init__(self, path: Path):
        self.path = path

    def run(self, *args) -> subprocess.CompletedProcess:
        return subprocess.run([str(self.path), *map(str, args)], capture_output=True, text=True, timeout=300)

    def json(self, *args):
        r = self.run(*args, "--json")
        assert r.returncode == 0, f"bfp {' '.join(map(str, args))}: {r.stderr}"
        return json.loads(r.stdout)

    def error(self, *args) -> str:
        r = self.run(*args)
        assert r.returncode == 2, f"bfp {' '.join(map(str, args))} did not fail: {r.stdout}"
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("bfp: "), r.stderr
        return lines[0][len("bfp: "):]


@pytest.fixture(scope="session")
def cli() -> Cli:
    return Cli(bfp_binary())


def yaml_value(v) -> str:
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else {math.inf: ".inf", -math.inf: "-.inf"}.get(v, ".nan")
    return str(v)


@pytest.fixture
def params_file(tmp_path):
    """A params file with `keys` (YAML written here, as a lab writes one)."""
    count = [0]

    def write(**keys) -> Path:
        count[0] += 1
        path = tmp_path / f"scene{count[0]}.yaml"
        lines = ["bfp_force_node:", "  ros__parameters:" + ("" if keys else " {}")]
        lines += [f"    {k}: {yaml_value(v)}" for k, v in keys.items()]
        path.write_text("\n".join(lines) + "\n")
        return path

    return write


# The ROS 2 message definitions the recordings' schemas need (the
# `mcap_ros2` writer serialises from them).
TIME = "================================================================================\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
HEADER = ("================================================================================\nMSG: std_msgs/Header\n"
          "builtin_interfaces/Time stamp\nstring frame_id\n" + TIME)
JOINT_STATE = ("std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n"
               + HEADER)
FLUID_PRESSURE = "std_msgs/Header header\nfloat64 fluid_pressure\nfloat64 variance\n" + HEADER


def write_inputs(path: Path, positions, stamps_ns, pressures, scene_yaml: str):
    """An MCAP of the node's inputs as a ros2 bag holds them: JointState
    samples (joint `piezo`), FluidPressure every 100th sample (Pa, with
    `pressures(i)`), the scene stored as the node stores it."""
    from mcap_ros2.writer import Writer

    def header(ns):
        return {"stamp": {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}, "frame_id": ""}

    with open(path, "wb") as f:
        w = Writer(f)
        js = w.register_msgdef("sensor_msgs/msg/JointState", JOINT_STATE)
        fp = w.register_msgdef("sensor_msgs/msg/FluidPressure", FLUID_PRESSURE)
        for i, (x, ns) in enumerate(zip(positions, stamps_ns)):
            if i % 100 == 0:
                w.write_message("/pipette/pressure", fp, {"header": header(ns), "fluid_pressure": pressures(i),
                                                          "variance": 0.0}, log_time=ns, publish_time=ns)
            w.write_message("/piezo/position", js, {"header": header(ns), "name": ["piezo"], "position": [x],
                                                    "velocity": [], "effort": []}, log_time=ns + 1, publish_time=ns)
        w.add_metadata("bfp_force.scene", {"params_yaml": scene_yaml, "node": "/bfp_force_node"})
        w.finish()


@pytest.fixture(scope="session")
def recording(tmp_path_factory, cli):
    """A BFP session of 8 contact cycles (the fake instrument's schedule at
    1 kHz, the positions from the pull scene's model), a sample past the
    pull end, the suction a little off 2.5 cmH2O; re-analysed by `bfp
    analyze -o` into a recording with estimates, wrenches, the stiffness
    and contact events, as the node writes them."""
    import fake_instrument as fi

    d = tmp_path_factory.mktemp("recording")
    scene = SCENES / "bfp_pull.yaml"
    cfg = fi.BfpSettings(cycles=8, bond_probability=0.7, seed=3)
    positions, _truths, _forces, stamps = fi.bfp_positions(cfg, str(scene), 1e-9)
    positions[len(positions) // 2] = 5e-6  # past the pull end: no state
    inputs = d / "inputs.mcap"
    write_inputs(inputs, positions, stamps, lambda i: 245.0 + 0.5 * math.sin(i / 500.0), scene.read_text())
    out = d / "session.mcap"
    r = cli.run("analyze", inputs, "--tier", "exact", "-o", out)
    assert r.returncode == 0, r.stderr
    return out
