"""Fixtures for the bfp_force_node tests (real rclpy, inside the private
network namespace of scripts/netns-run.sh).

- `binaries`: builds bfp_force_node and bfp once per session (release).
- `reference`: `bfp solve --json` (from the `bfp_force` Python package), cached.
- `peer`: an rclpy node in a context of its own, on the module's domain
  (each test module sets DOMAIN = <its own ROS_DOMAIN_ID>).
- `start_node` / `module_node`: start bfp_force_node with a params file,
  wait for its ready line; everything started is killed at teardown.
- `start_instrument`: tests/rclpy/fake_instrument.py as a subprocess.
- Every test has a deadline (default 120 s, `@pytest.mark.timeout(S)`):
  an alarm fails the test, and a hard watchdog dumps the stacks and exits
  if even that cannot run, so a hang fails CI instead of stalling it.
"""
from __future__ import annotations

import faulthandler
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import node_harness as nh  # noqa: E402

try:
    import bfp_force  # noqa: E402,F401
except ImportError as e:
    raise ImportError(f"{e}: the rclpy tests take their expected forces from the bfp_force Python package; "
                      "install it into .venv with scripts/setup-python.sh") from e

DEFAULT_TIMEOUT = 120.0


def pytest_configure(config):
    config.addinivalue_line("markers", "timeout(seconds): deadline of one test (default 120 s)")


_BUILD_ERROR = None


def pytest_sessionstart(session):
    # Build before the first test, outside every test's deadline: on a fresh
    # machine this build takes minutes (the bins-only feature set is a second
    # build of the library after `cargo build --all-targets`).
    global _BUILD_ERROR
    try:
        nh.build_binaries()
    except (nh.HarnessError, subprocess.TimeoutExpired) as e:
        _BUILD_ERROR = str(e)


class DeadlineExceeded(Exception):
    pass


@pytest.fixture(autouse=True)
def _deadline(request):
    marker = request.node.get_closest_marker("timeout")
    limit = float(marker.args[0]) if marker else DEFAULT_TIMEOUT

    def on_alarm(_sig, _frame):
        raise DeadlineExceeded(f"{request.node.nodeid} exceeded its {limit:.0f} s deadline")

    old = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, limit)
    faulthandler.dump_traceback_later(limit + 60, exit=True)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
        faulthandler.cancel_dump_traceback_later()


@pytest.fixture(scope="session")
def binaries():
    if _BUILD_ERROR is not None:
        pytest.fail(_BUILD_ERROR)
    faulthandler.dump_traceback_later(1900, exit=True)
    try:
        return nh.build_binaries()
    except subprocess.TimeoutExpired:
        pytest.fail("cargo build took longer than 30 min")
    except nh.HarnessError as e:
        pytest.fail(str(e))
    finally:
        faulthandler.cancel_dump_traceback_later()


@pytest.fixture(scope="session")
def reference():
    return nh.Reference()


@pytest.fixture(scope="session")
def scenes(tmp_path_factory):
    """launch_config/<scene>.yaml rewritten under the `/**` key, so a node in
    any namespace takes them (the launch files' bare `bfp_force_node:` key
    applies only in the root namespace, by the ROS 2 rules)."""
    d = tmp_path_factory.mktemp("scenes")
    return {p.stem: nh.write_params(d / p.name, p.stem) for p in sorted(nh.SCENES.glob("*.yaml"))}


@pytest.fixture(scope="module")
def domain(request):
    d = getattr(request.module, "DOMAIN", None)
    assert isinstance(d, int), f"{request.module.__name__} must set DOMAIN = <its own ROS_DOMAIN_ID>"
    return d


@pytest.fixture(scope="module")
def peer(domain):
    p = nh.Peer(domain, name="bfp_test_peer")
    yield p
    p.close()


class Starter:
    """Starts nodes and instruments; kills whatever is left at teardown."""

    def __init__(self, domain: int, get_binaries, log_dir: Path):
        self.domain = domain
        self._get_binaries = get_binaries  # built on first use: instruments need no cargo
        self.log_dir = log_dir
        self.nodes: list[nh.NodeProcess] = []
        self.procs: list[subprocess.Popen] = []

    def node(self, params: Path | None = None, *extra, namespace: str | None = None,
             node_name: str | None = None, ready_timeout: float = 20.0, env: dict | None = None,
             wait: bool = True, prefix=()) -> nh.NodeProcess:
        args: list[str] = []
        if params is not None:
            args += ["--params-file", str(params)]
        args += list(extra)
        ros_args = []
        if namespace:
            ros_args += ["-r", f"__ns:={namespace}"]
        if node_name:
            ros_args += ["-r", f"__node:={node_name}"]
        if ros_args:
            args += ["--ros-args", *ros_args]
        log = self.log_dir / f"node{len(self.nodes)}.log"
        n = nh.NodeProcess(args, self.domain, env=env, binary=self._get_binaries()["node"], log_path=log,
                           prefix=prefix)
        self.nodes.append(n)
        if wait:
            n.wait_ready(ready_timeout)
        return n

    def instrument(self, *args, namespace: str = "/", stdout=subprocess.PIPE) -> subprocess.Popen:
        env = dict(os.environ, ROS_DOMAIN_ID=str(self.domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
        p = subprocess.Popen(
            ["env", "--default-signal=INT", sys.executable, str(HERE / "fake_instrument.py"),
             "--namespace", namespace, "--domain", str(self.domain), *map(str, args)],
            stdout=stdout, stderr=subprocess.PIPE, text=True, env=env, start_new_session=True,
        )
        self.procs.append(p)
        return p

    def cleanup(self):
        for n in self.nodes:
            n.kill()
        for p in self.procs:
            if p.poll() is None:
                try:
                    os.killpg(p.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                try:
                    p.wait(5)
                except subprocess.TimeoutExpired:
                    pass


@pytest.fixture
def starter(request, domain, tmp_path):
    s = Starter(domain, lambda: request.getfixturevalue("binaries"), tmp_path)
    yield s
    s.cleanup()


@pytest.fixture
def start_node(starter):
    return starter.node


@pytest.fixture
def start_instrument(starter):
    return starter.instrument


@pytest.fixture(scope="module")
def module_starter(request, domain, tmp_path_factory):
    s = Starter(domain, lambda: request.getfixturevalue("binaries"), tmp_path_factory.mktemp("nodes"))
    yield s
    s.cleanup()


def wait_until(pred, timeout: float, what: str, interval: float = 0.05):
    """Poll pred() until true or the deadline; raises with `what`."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return
        time.sleep(interval)
    raise nh.HarnessError(f"timed out after {timeout} s waiting for {what}")
