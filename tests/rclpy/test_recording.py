"""The node's --record bag (issue 5), read by the tools labs use: a
fake-instrument session of known length (1 kHz x 10 s, a pressure step) is
recorded, the node stopped with SIGINT, and the file read with the Python
`mcap` + `mcap-ros2-support` readers and with rosbags' AnyReader: every
message decodes, the counts match what was published and received (0 lost),
schemas carry every dependency, log times are ordered, the summary section
and the scene metadata are there. SIGKILL during a recording leaves the
chunks up to the last flush readable with the non-seeking stream reader.
`bfp analyze --tier exact` on the bag reproduces `bfp solve`."""
import csv
import json
import re
import signal
import subprocess
import time
from collections import Counter, defaultdict

import pytest

import fake_instrument as fi
import node_harness as nh

DOMAIN = 178
NS = "/rec"
RATE, SECONDS = 1000, 10
N = RATE * SECONDS
START_S = 1_700_000_000
PIEZO, PRESSURE_T = f"{NS}/piezo/position", f"{NS}/pipette/pressure"
ESTIMATE, WRENCH, STIFFNESS = f"{NS}/force/estimate", f"{NS}/force/wrench", f"{NS}/stiffness"
DIAGNOSTICS = "/diagnostics"
PARAMETER_EVENTS = "/parameter_events"  # the node's accepted parameter changes (none in this session)
EVENTS = f"{NS}/contact_events"  # registered at start; this session may have no cycles
TYPES = {PIEZO: "sensor_msgs/msg/JointState", PRESSURE_T: "sensor_msgs/msg/FluidPressure",
         ESTIMATE: "bfp_interfaces/msg/ForceEstimate", WRENCH: "geometry_msgs/msg/WrenchStamped",
         STIFFNESS: "bfp_interfaces/msg/Stiffness", DIAGNOSTICS: "diagnostic_msgs/msg/DiagnosticArray",
         PARAMETER_EVENTS: "rcl_interfaces/msg/ParameterEvent", EVENTS: "bfp_interfaces/msg/ContactEvent"}


@pytest.fixture(scope="module")
def session(module_starter, peer, tmp_path_factory, scenes):
    """One recorded session; what was published and what the peer received."""
    from bfp_interfaces.msg import ForceEstimate
    from geometry_msgs.msg import WrenchStamped

    bag = tmp_path_factory.mktemp("bag") / "session.mcap"
    est = peer.collect(ForceEstimate, ESTIMATE, keep=lambda m: (fi.stamp_ns(m.header), m.valid))
    wr = peer.collect(WrenchStamped, WRENCH, keep=lambda m: fi.stamp_ns(m.header))
    node = module_starter.node(scenes["bfp_pull"], "--record", str(bag), namespace=NS)
    peer.wait_matched(subscriptions=[est, wr])
    probes = nh.probe(peer, NS, [est, wr])  # recorded too: told apart by their stamps
    log = bag.with_suffix(".published.jsonl")
    p = module_starter.instrument(
        "--wave", "triangle", "--amplitude", "1.5e-6", "--offset=-1e-7", "--period", "2", "--rate", RATE,
        "--count", N, "--stamp", "synthetic", "--stamp-start", START_S, "--pressure-steps", "245.16625,300",
        "--pressure-dwell", "5", "--pressure-rate", "10", "--wait-subscribers", "1", "--linger", "1",
        "--quiet", "--log", log, namespace=NS)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 0, err
    summary = json.loads(out.strip().splitlines()[-1])
    est.wait_for(lambda xs: sum(1 for s, _ in xs if not nh.is_probe(s)) >= N, 30, f"{N} estimates")
    received = [x for x in est.snapshot() if not nh.is_probe(x[0])]
    n_valid = sum(1 for _, v in received if v)
    wr.wait_for(lambda xs: sum(1 for s in xs if not nh.is_probe(s)) >= n_valid, 20, "wrenches")
    time.sleep(1.2)  # let at least one more 1 Hz diagnostics go into the bag
    rc = node.stop(signal.SIGINT, timeout=20)
    assert rc == 0, node.output()
    published = [json.loads(l) for l in log.read_text().splitlines()]
    s = {
        "bag": bag, "summary": summary, "estimates": list(received), "probes": probes,
        "wrenches": [s for s in wr.snapshot() if not nh.is_probe(s)],
        "piezo": [(r["stamp_ns"], r["position"]) for r in published if r["topic"] == fi.PIEZO_TOPIC],
        "pressure": [(r["stamp_ns"], r["pressure"]) for r in published if r["topic"] == fi.PRESSURE_TOPIC],
        "node_output": node.output(200),
    }
    peer.destroy(est)
    peer.destroy(wr)
    return s


def read_all(path):
    """(schema, channel, message, decoded) in file order, via mcap-ros2-support."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        return list(reader.iter_decoded_messages(log_time_order=False))


@pytest.fixture(scope="module")
def decoded(session):
    return read_all(session["bag"])


@pytest.mark.timeout(120)
def test_sigint_leaves_a_finished_ros2_bag_with_a_summary(session):
    from mcap.reader import make_reader

    with open(session["bag"], "rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        summary = reader.get_summary()
        assert header.profile == "ros2"
        assert summary is not None, "no summary section (not finished)"
        assert summary.statistics is not None and summary.statistics.message_count > 2 * N
        assert summary.chunk_indexes, "not chunked"
        assert {ci.compression for ci in summary.chunk_indexes} == {"zstd"}
        topics = {c.topic for c in summary.channels.values()}
        assert set(TYPES) <= topics, topics
        counted = Counter()
        for _, channel, _ in reader.iter_messages(log_time_order=False):
            counted[channel.id] += 1
        assert dict(counted) == {k: v for k, v in summary.statistics.channel_message_counts.items() if v}
        assert sum(counted.values()) == summary.statistics.message_count


@pytest.mark.timeout(120)
def test_every_message_decodes_and_the_counts_match_published_and_received(session, decoded):
    by_topic = defaultdict(list)
    probes = defaultdict(int)
    for schema, channel, message, msg in decoded:
        assert schema.name == TYPES.get(channel.topic, schema.name)
        if channel.topic in (PIEZO, ESTIMATE, WRENCH) and nh.is_probe(fi.stamp_ns(msg.header)):
            probes[channel.topic] += 1  # the readiness probes before the session
            continue
        by_topic[channel.topic].append((message, msg))
    assert probes[PIEZO] == probes[ESTIMATE] == session["probes"] >= 1
    piezo = by_topic[PIEZO]
    assert len(piezo) == N == session["summary"]["piezo_total"], "piezo samples lost in the bag"
    assert [fi.stamp_ns(m.header) for _, m in piezo] == [s for s, _ in session["piezo"]]
    positions = dict(session["piezo"])
    assert all(m.position[0] == positions[fi.stamp_ns(m.header)] for _, m in piezo)
    assert len(by_topic[PRESSURE_T]) == len(session["pressure"]) == 100
    assert [m.fluid_pressure for _, m in by_topic[PRESSURE_T]] == [p for _, p in session["pressure"]]
    est = by_topic[ESTIMATE]
    assert len(est) == N == len(session["estimates"]), "estimates lost in the bag"
    assert [fi.stamp_ns(m.header) for _, m in est] == [s for s, _ in session["estimates"]]
    assert [m.valid for _, m in est] == [v for _, v in session["estimates"]]
    assert len(by_topic[WRENCH]) == len(session["wrenches"]) == sum(1 for _, v in session["estimates"] if v)
    stiff = [m for _, m in by_topic[STIFFNESS]]
    assert len(stiff) >= 2 and stiff[0].pressure == pytest.approx(nh.PRESSURE)
    assert any(s.pressure == pytest.approx(300.0) for s in stiff), [s.pressure for s in stiff]
    diags = by_topic[DIAGNOSTICS]
    assert len(diags) >= SECONDS - 1, "diagnostics at about 1 Hz"
    assert all(len(m.status) >= 1 for _, m in diags)


def schema_blocks(text):
    """{type: definition} of a ros2msg schema: the main type first ('' key),
    then every 'MSG: pkg/Type' block."""
    parts = re.split(r"^={80}\n", text, flags=re.M)
    blocks = {"": parts[0]}
    for part in parts[1:]:
        first, _, rest = part.partition("\n")
        assert first.startswith("MSG: "), first
        blocks[first[5:].strip()] = rest
    return blocks


PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
              "uint32", "int64", "uint64", "string", "wstring", "time", "duration"}


def referenced_types(definition, package):
    for line in definition.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        ty, name = line.split()[:2]
        if "=" in name or "=" in ty:  # a constant
            continue
        ty = re.sub(r"\[.*\]$", "", ty)
        ty = re.sub(r"<=\d+$", "", ty)
        if ty in PRIMITIVES:
            continue
        if ty == "Header":
            ty = "std_msgs/Header"
        yield ty if "/" in ty else f"{package}/{ty}"


@pytest.mark.timeout(60)
def test_schemas_carry_every_dependency_and_channels_the_rosbag2_keys(session):
    from mcap.reader import make_reader

    with open(session["bag"], "rb") as f:
        summary = make_reader(f).get_summary()
    for ch in summary.channels.values():
        assert ch.message_encoding == "cdr", ch.topic
        assert "offered_qos_profiles" in ch.metadata, ch.topic
        schema = summary.schemas[ch.schema_id]
        assert schema.encoding == "ros2msg", ch.topic
        assert schema.name == TYPES[ch.topic], (ch.topic, schema.name)
        blocks = schema_blocks(schema.data.decode())
        pkg = schema.name.split("/")[0]
        defined = {k.replace("/msg/", "/") for k in blocks if k}
        todo = [("", pkg)]
        seen = set()
        while todo:
            key, p = todo.pop()
            for dep in referenced_types(blocks[key], p):
                assert dep in defined, f"{schema.name}: {dep} used but not included"
                if dep not in seen:
                    seen.add(dep)
                    todo.append((next(k for k in blocks if k.replace("/msg/", "/") == dep), dep.split("/")[0]))
        assert len(set(k for k in blocks if k)) == len(blocks) - 1, "a dependency included twice"
        if "std_msgs/Header" in seen:
            assert "builtin_interfaces/Time" in seen


@pytest.mark.timeout(60)
def test_log_times_are_ordered_and_publish_times_are_the_stamps(session, decoded):
    """Per topic, log times never go back in the file; across topics the
    file interleaves inputs (logged at receipt) with the outputs of earlier
    samples, a few ms apart at most; every chunk's index brackets its
    messages' log times, so a reader in log-time order (ros2 bag play,
    Foxglove) gets them sorted. Publish time = header stamp."""
    last = {}
    prev = 0
    worst = 0
    for _, channel, message, msg in decoded:
        assert message.log_time >= last.get(channel.topic, 0), f"{channel.topic}: log time went back"
        last[channel.topic] = message.log_time
        worst = max(worst, prev - message.log_time)
        prev = max(prev, message.log_time)
        if channel.topic in (PIEZO, PRESSURE_T, ESTIMATE, WRENCH):
            assert message.publish_time == fi.stamp_ns(msg.header), channel.topic
    assert worst < 50_000_000, f"a message logged {worst / 1e6:.1f} ms before one earlier in the file"
    # Log time is the receipt time: the 10 s session spans about 10 s.
    piezo = [m.log_time for _, c, m, d in decoded if c.topic == PIEZO and not nh.is_probe(fi.stamp_ns(d.header))]
    span = (piezo[-1] - piezo[0]) / 1e9
    assert SECONDS * 0.9 < span < SECONDS * 1.5, span
    # The chunk indexes bracket their chunks' messages.
    from mcap.reader import make_reader
    from mcap.records import Chunk, Message
    from mcap.stream_reader import StreamReader, breakup_chunk

    with open(session["bag"], "rb") as f:
        index = sorted(make_reader(f).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
    with open(session["bag"], "rb") as f:
        chunks = [r for r in StreamReader(f, emit_chunks=True).records if isinstance(r, Chunk)]
    assert len(chunks) == len(index) > 1
    for ci, chunk in zip(index, chunks):
        times = [r.log_time for r in breakup_chunk(chunk) if isinstance(r, Message)]
        if not times:  # a chunk of schema and channel records only
            continue
        assert (min(times), max(times)) == (ci.message_start_time, ci.message_end_time)
        assert (chunk.message_start_time, chunk.message_end_time) == (min(times), max(times))
    # And read in log-time order, the whole bag is sorted.
    with open(session["bag"], "rb") as f:
        ordered = [m.log_time for _, _, m in make_reader(f).iter_messages(log_time_order=True)]
    assert ordered == sorted(ordered) and len(ordered) == len(decoded)


@pytest.mark.timeout(60)
def test_the_scene_is_stored_as_metadata(session):
    import yaml
    from mcap.reader import make_reader

    with open(session["bag"], "rb") as f:
        metas = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
    assert "bfp_force.scene" in metas, sorted(metas)
    doc = yaml.safe_load(metas["bfp_force.scene"]["params_yaml"])
    (entry,) = doc.values()
    p = entry["ros__parameters"]
    scene = nh.scene_params("bfp_pull")
    for k in ("contact", "pipette_radius", "cell_radius", "contact_radius", "projection_length", "pressure"):
        assert p[k] == scene[k], k


@pytest.mark.timeout(120)
def test_rosbags_anyreader_reads_and_deserialises_every_message(session, decoded):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    counts = Counter(c.topic for _, c, _, _ in decoded)
    got = Counter()
    with AnyReader([session["bag"]], default_typestore=get_typestore(Stores.ROS2_KILTED)) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == TYPES  # every channel, messages or not
        for conn, _t, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            got[conn.topic] += 1
            if conn.topic == ESTIMATE:
                assert msg.tier in ("linear", "table", "exact")
    assert got == counts


@pytest.mark.timeout(90)
def test_sigkill_leaves_the_flushed_chunks_readable(start_node, peer, tmp_path, scenes):
    """The recorder flushes a chunk at least every 250 ms (src/record): after
    SIGKILL the stream reader gets every message up to the last flush, an
    unbroken prefix of what was sent, losing at most about a second's worth."""
    from mcap.stream_reader import StreamReader
    from mcap.records import Channel, Message, Schema
    from mcap_ros2.decoder import DecoderFactory

    bag = tmp_path / "killed.mcap"
    ns = "/rec_kill"
    node = start_node(scenes["bfp_pull"], "--record", str(bag), namespace=ns)
    rig = nh.Rig(peer, ns).wait_matched()
    try:
        rig.set_pressure(nh.PRESSURE)
        xs = fi.waveform("triangle", 1000, 3.0, amplitude=1e-6, period=1.0)
        stamps = rig.inst.stream(xs, 1000)
        rig.estimates_for(stamps, 20)  # all of it went through the node
        # Keep streaming while it dies: a kill in the middle of work.
        more = fi.waveform("triangle", 1000, 0.3, amplitude=1e-6, period=1.0)
        rig.inst.stream(more, 1000)
        node.send(signal.SIGKILL)
        assert node.wait(10) == -signal.SIGKILL
        published = list(rig.inst.published.piezo)
    finally:
        rig.close()
    data = bag.read_bytes()
    assert len(data) > 0
    schemas, channels, piezo, other = {}, {}, [], 0
    factory = DecoderFactory()
    error = None
    try:
        for rec in StreamReader(bag.open("rb"), validate_crcs=True).records:
            if isinstance(rec, Schema):
                schemas[rec.id] = rec
            elif isinstance(rec, Channel):
                channels[rec.id] = rec
            elif isinstance(rec, Message):
                ch = channels[rec.channel_id]
                sc = schemas[ch.schema_id]
                msg = factory.decoder_for(ch.message_encoding, sc)(rec.data)  # every one decodes
                if ch.topic == f"{ns}/piezo/position":
                    piezo.append(fi.stamp_ns(msg.header))
                else:
                    other += 1
    except Exception as e:  # the torn tail
        error = e
    # An unbroken prefix of the samples sent before the kill (probes and the
    # stream)...
    sent = [st for st, _ in published]
    assert piezo == sent[:len(piezo)], "the readable messages are not a prefix of what was sent"
    # ...missing at most about a second at 1 kHz (flush every 250 ms + queue).
    assert len(piezo) >= len(sent) - 1000, f"only {len(piezo)} of {len(sent)} samples readable ({error})"
    assert other > len(piezo), "outputs recorded too"


@pytest.mark.timeout(120)
def test_bfp_analyze_exact_reproduces_bfp_solve_for_the_recorded_samples(session, binaries, reference, tmp_path, scenes):
    bfp = binaries["bfp"]
    if "analyze" not in subprocess.run([str(bfp), "--help"], capture_output=True, text=True, timeout=30).stdout:
        pytest.skip("bfp analyze does not exist yet")
    out = tmp_path / "analysis.csv"
    r = subprocess.run([str(bfp), "analyze", str(session["bag"]), "--tier", "exact", "--csv", str(out)],
                       capture_output=True, text=True, timeout=90)
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == N + session["probes"], "one row per recorded piezo sample"
    rows = [row for row in rows if float(row["stamp"]) >= START_S]  # the readiness probes: stamps ~1 s
    for col in ("log_time", "deflection", "force", "contact_radius", "valid"):
        assert col in rows[0], rows[0].keys()
    positions = [x for _, x in session["piezo"]]
    # Pull scene, piezo_sign +1, zero 0: the deflection is the position.
    # (dD of the exact shape: X to the solver's tolerance.)
    assert [float(row["deflection"]) for row in rows] == pytest.approx(positions, rel=1e-9, abs=1e-18)
    assert all(row["valid"].lower() == "true" for row in rows)
    # The pressure in use: the recorded one at that point of the bag. Inputs
    # on two topics have no order between them, so near the step at 5 s
    # (sample 5000) a few samples may still use the old one: one switch,
    # within 50 ms of the step.
    pressures = [float(row["pressure"]) for row in rows]
    assert set(pressures) == {nh.PRESSURE, 300.0}
    switch = next(i for i, p in enumerate(pressures) if p == 300.0)
    assert all(p == 300.0 for p in pressures[switch:]) and abs(switch - 5000) <= 50, switch
    # Every 250th sample and the ones around the pressure step.
    pick = sorted(set(range(0, N, 250)) | set(range(switch - 5, switch + 6)) | {N - 1})
    for pressure in (nh.PRESSURE, 300.0):
        idx = [i for i in pick if pressures[i] == pressure]
        assert idx, pressure
        refs = reference.solve_many(scenes["bfp_pull"], [positions[i] for i in idx], pressure=pressure)
        for i, ref in zip(idx, refs):
            row = rows[i]
            assert float(row["force"]) == pytest.approx(ref["force"], rel=1e-6, abs=1e-18), (i, positions[i])
            assert float(row["contact_radius"]) == pytest.approx(ref["contact_radius"], rel=1e-6), i
    # The live estimates (auto, budget 1e-3) agree with the exact re-analysis,
    # away from the pressure switch: there a pressure message and a piezo
    # sample sent together on two topics reach the node and the recorder in
    # either order (DDS orders nothing across topics), so the live estimate
    # may have used the old pressure where the re-analysis uses the new.
    if "live_force" in rows[0]:
        for i in range(0, len(rows), 100):
            if abs(i - switch) <= 50:
                continue
            row = rows[i]
            f, live = float(row["force"]), float(row["live_force"])
            assert abs(live - f) <= 1e-3 * abs(f) + 1e-18, row
