"""rosbag2's own description inside the node's --record bag, and `bfp
recover` after a SIGKILL (issue 23).

A short session is recorded and the node stopped with SIGINT; the `rosbag2`
metadata record's `serialized_metadata` (rosbag2's BagMetadata, version 9)
is parsed with yaml and checked against the file itself, read with the
Python `mcap` + `mcap-ros2-support` readers (counts per channel, log times)
and with rosbags' AnyReader, and every channel's `topic_type_hash` against
the installed Kilted interface packages' json. Then a node is SIGKILLed
while recording and `bfp recover` rewrites the torn file: the result opens
with its summary and holds every message of the killed file's whole chunks
(read with mcap's non-seeking stream reader), with the scene."""
import json
import os
import signal
import subprocess
from collections import Counter
from pathlib import Path

import pytest

import fake_instrument as fi
import node_harness as nh

DOMAIN = 231
NS = "/bagmeta"
VENV_SHARE = Path(__file__).resolve().parents[2] / ".venv" / "share"

# The keys of rosbag2's convert<BagMetadata>::encode (rosbag2_storage/yaml.hpp).
BAG_KEYS = {"version", "storage_identifier", "duration", "starting_time", "message_count",
            "topics_with_message_count", "compression_format", "compression_mode",
            "relative_file_paths", "files", "custom_data", "ros_distro"}
TOPIC_KEYS = {"name", "type", "serialization_format", "offered_qos_profiles", "type_description_hash"}


def installed_hash(type_name):
    """The RIHS01 hash the Kilted package's generated json gives the type."""
    pkg, kind, name = type_name.split("/")
    doc = json.loads((VENV_SHARE / pkg / kind / f"{name}.json").read_text())
    (h,) = [x["hash_string"] for x in doc["type_hashes"] if x["type_name"] == type_name]
    return h


def rosbag2_records(path):
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        return [m.metadata for m in make_reader(f).iter_metadata() if m.name == "rosbag2"]


def counted(path):
    """Per topic: messages (each decoded by mcap-ros2-support) and log times."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    counts, times = Counter(), []
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, message, _decoded in reader.iter_decoded_messages(log_time_order=False):
            counts[channel.topic] += 1
            times.append(message.log_time)
    return counts, times


@pytest.fixture(scope="module")
def session(module_starter, peer, tmp_path_factory, scenes):
    bag = tmp_path_factory.mktemp("bag") / "session.mcap"
    node = module_starter.node(scenes["bfp_pull"], "--record", str(bag), namespace=NS)
    rig = nh.Rig(peer, NS).wait_matched()
    try:
        rig.set_pressure(nh.PRESSURE)
        stamps = rig.inst.stream(fi.waveform("triangle", 1000, 2.0, amplitude=1e-6, period=1.0), 1000)
        rig.estimates_for(stamps, 20)
        rc = node.stop(signal.SIGINT, timeout=20)
        assert rc == 0, node.output()
    finally:
        rig.close()
    return bag


@pytest.mark.timeout(120)
def test_the_rosbag2_record_describes_the_bag_as_rosbag2_does(session):
    import yaml
    from mcap.reader import make_reader

    (record,) = rosbag2_records(session)  # once
    assert set(record) == {"serialized_metadata"}
    meta = yaml.safe_load(record["serialized_metadata"])
    assert set(meta) == BAG_KEYS, sorted(meta)
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    counts, times = counted(session)
    assert sum(counts.values()) > 2000
    assert meta["message_count"] == sum(counts.values())
    assert meta["starting_time"] == {"nanoseconds_since_epoch": min(times)}
    assert meta["duration"] == {"nanoseconds": max(times) - min(times)}
    assert meta["relative_file_paths"] == [session.name]
    assert meta["files"] == [{"path": session.name, "starting_time": meta["starting_time"],
                              "duration": meta["duration"], "message_count": meta["message_count"]}]
    assert meta["compression_format"] == "" and meta["compression_mode"] == ""
    assert meta["ros_distro"] == os.environ.get("ROS_DISTRO", "kilted")
    with open(session, "rb") as f:
        summary = make_reader(f).get_summary()
    channels = {c.topic: c for c in summary.channels.values()}
    listed = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert set(listed) == set(channels)  # every channel, with messages or not
    for topic, t in listed.items():
        m, ch = t["topic_metadata"], channels[topic]
        assert set(m) == TOPIC_KEYS, topic
        assert t["message_count"] == counts[topic], topic
        assert m["type"] == summary.schemas[ch.schema_id].name
        assert m["serialization_format"] == "cdr"
        qos = yaml.safe_load(ch.metadata["offered_qos_profiles"])
        assert m["offered_qos_profiles"] == qos, topic
        assert qos[0]["history"] == "keep_last" and qos[0]["reliability"] in ("reliable", "best_effort")
        assert m["type_description_hash"] == ch.metadata["topic_type_hash"] == installed_hash(m["type"]), topic


@pytest.mark.timeout(120)
def test_rosbags_reads_the_same_counts_and_times(session):
    import yaml
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    (record,) = rosbag2_records(session)
    meta = yaml.safe_load(record["serialized_metadata"])
    listed = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    got = Counter()
    with AnyReader([session], default_typestore=get_typestore(Stores.ROS2_KILTED)) as reader:
        assert {c.topic: c.msgcount for c in reader.connections} == listed
        assert reader.message_count == meta["message_count"]
        assert reader.start_time == meta["starting_time"]["nanoseconds_since_epoch"]
        assert reader.end_time - 1 == reader.start_time + meta["duration"]["nanoseconds"]
        for conn, _t, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            got[conn.topic] += 1
    assert {k: v for k, v in listed.items() if v} == dict(got)


def stream_messages(path):
    """(topic, log time, publish time, data) of every message the
    non-seeking stream reader gets from a torn file, and the scene."""
    from mcap.records import Channel, Message, Metadata
    from mcap.stream_reader import StreamReader

    channels, out, scene = {}, [], None
    try:
        for rec in StreamReader(open(path, "rb"), validate_crcs=True).records:
            if isinstance(rec, Channel):
                channels[rec.id] = rec.topic
            elif isinstance(rec, Message):
                out.append((channels[rec.channel_id], rec.log_time, rec.publish_time, rec.data))
            elif isinstance(rec, Metadata) and rec.name == "bfp_force.scene":
                scene = rec.metadata
    except Exception:  # the torn tail
        pass
    return out, scene


@pytest.mark.timeout(120)
def test_bfp_recover_completes_a_recording_killed_mid_stream(start_node, peer, tmp_path, scenes, binaries):
    import yaml
    from mcap.reader import make_reader

    bag = tmp_path / "killed.mcap"
    ns = "/bagmeta_kill"
    node = start_node(scenes["bfp_pull"], "--record", str(bag), namespace=ns)
    rig = nh.Rig(peer, ns).wait_matched()
    try:
        rig.set_pressure(nh.PRESSURE)
        stamps = rig.inst.stream(fi.waveform("triangle", 1000, 2.0, amplitude=1e-6, period=1.0), 1000)
        rig.estimates_for(stamps, 20)
        # Killed while samples still arrive: a chunk is torn.
        rig.inst.stream(fi.waveform("triangle", 1000, 0.3, amplitude=1e-6, period=1.0), 1000)
        node.send(signal.SIGKILL)
        assert node.wait(10) == -signal.SIGKILL
    finally:
        rig.close()
    with open(bag, "rb") as f:
        try:
            torn_summary = make_reader(f).get_summary()
        except Exception:  # no footer to find it by
            torn_summary = None
    assert torn_summary is None, "the killed file was finished"
    whole, scene = stream_messages(bag)
    assert len(whole) > 2000 and scene is not None
    assert not rosbag2_records_stream(bag), "a killed recording has no rosbag2 record"

    out = tmp_path / "recovered.mcap"
    r = subprocess.run([str(binaries["bfp"]), "recover", str(bag), str(out)],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    with open(out, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        channels = {c.id: c.topic for c in summary.channels.values()}
        got = [(channels[m.channel_id], m.log_time, m.publish_time, m.data)
               for _, _, m in reader.iter_messages(log_time_order=False)]
        metas = {m.name: m.metadata for m in reader.iter_metadata()}
    assert got[:len(whole)] == whole, "the whole chunks' messages, in order"
    assert summary.statistics.message_count == len(got)
    assert metas["bfp_force.scene"] == scene
    meta = yaml.safe_load(metas["rosbag2"]["serialized_metadata"])
    assert meta["message_count"] == len(got)
    assert meta["relative_file_paths"] == [out.name]
    per_topic = Counter(t for t, *_ in got)
    assert {t["topic_metadata"]["name"]: t["message_count"]
            for t in meta["topics_with_message_count"] if t["message_count"]} == dict(per_topic)
    # The report: the count kept, and each topic's.
    assert f"{len(got)} messages" in r.stdout, r.stdout
    for topic, n in per_topic.items():
        assert any(line.split() == [topic, str(n)] for line in r.stdout.splitlines()), (topic, r.stdout)
    assert "dropped at the end:" in r.stdout
    # And the recovered file analyses.
    a = subprocess.run([str(binaries["bfp"]), "analyze", str(out), "--tier", "linear", "--json"],
                       capture_output=True, text=True, timeout=90)
    assert a.returncode == 0, a.stderr
    assert json.loads(a.stdout)["samples"] == per_topic[f"{ns}/piezo/position"]


def rosbag2_records_stream(path):
    from mcap.records import Metadata
    from mcap.stream_reader import StreamReader

    found = []
    try:
        for rec in StreamReader(open(path, "rb")).records:
            if isinstance(rec, Metadata) and rec.name == "rosbag2":
                found.append(rec)
    except Exception:
        pass
    return found
