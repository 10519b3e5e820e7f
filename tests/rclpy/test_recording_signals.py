"""A recording is always finished: two SIGINTs 0 to 20 ms apart (what GNU
`timeout` and `ros2 launch` with a terminal's Ctrl-C deliver) during a
`--demo --record` session leave, in 20 runs out of 20, a file the mcap
library opens by its summary, holding every piezo sample the node received
before the first signal (up to the last few demo periods before it, and no
hole: the demo stamps its 200 Hz samples with the wall clock, so a gap of a
few periods is its own jitter on a loaded machine, a hole of 100 ms is not)
and the estimate of each of them."""
import signal
import time

import pytest

DOMAIN = 222
RUNS = 20
DEMO_PERIOD_NS = 5_000_000  # the demo's 200 Hz


def read(path):
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None, f"{path}: no summary (an unfinished file)"
        out = {}
        for schema, channel, message in reader.iter_messages():
            out.setdefault(channel.topic, []).append((message.log_time, message.data))
    return out


def stamp_ns(cdr: bytes) -> int:
    # std_msgs/Header first: int32 sec, uint32 nanosec after the 4-byte encapsulation.
    sec = int.from_bytes(cdr[4:8], "little", signed=True)
    nsec = int.from_bytes(cdr[8:12], "little")
    return sec * 1_000_000_000 + nsec


@pytest.mark.timeout(600)
def test_double_sigint_never_leaves_a_recording_unfinished(start_node, tmp_path):
    for i in range(RUNS):
        spacing = 0.020 * i / (RUNS - 1)
        bag = tmp_path / f"run{i}.mcap"
        node = start_node(None, "--demo", "--record", str(bag))
        time.sleep(1.0)
        first = time.time_ns()
        node.send(signal.SIGINT)
        if spacing > 0:
            time.sleep(spacing)
        node.send(signal.SIGINT)
        rc = node.wait(30)
        assert rc in (0, 130), f"run {i} ({spacing * 1e3:.1f} ms): exit {rc}\n{node.output()}"
        topics = read(bag)
        piezo = topics.get("/piezo/position", [])
        assert len(piezo) >= 100, f"run {i}: {len(piezo)} piezo samples in a 1 s session"
        # Up to the first signal: the last sample received is at most a few
        # demo periods before it.
        assert first - piezo[-1][0] < 200_000_000, f"run {i}: the tail before the signal is missing"
        stamps = sorted(stamp_ns(d) for _, d in piezo)
        gaps = [b - a for a, b in zip(stamps, stamps[1:])]
        assert max(gaps) < 20 * DEMO_PERIOD_NS, f"run {i}: a hole of {max(gaps) * 1e-6:.1f} ms in the piezo samples"
        answered = {stamp_ns(d) for _, d in topics.get("/force/estimate", [])}
        assert set(stamps) <= answered, f"run {i}: {len(set(stamps) - answered)} samples without their estimate"
