"""docs/foxglove-layout.json, the Foxglove layout docs/recording.md names: it
parses; its plots show force, contact radius and pressure against time; it
has the diagnostics and the stiffness; and every topic it names is one the
node publishes, with a type whose fields the layout's message paths reach."""
import importlib
import json
import re
import time

import pytest

import node_harness as nh

DOMAIN = 204
LAYOUT = nh.ROOT / "docs" / "foxglove-layout.json"


def layout():
    return json.loads(LAYOUT.read_text())


def panel_ids(node):
    if isinstance(node, str):
        return [node]
    return panel_ids(node["first"]) + panel_ids(node["second"])


def message_paths(doc):
    """(topic, [field, ...]) of every message path and topic in the layout."""
    out = []
    for cfg in doc["configById"].values():
        for p in cfg.get("paths", []):
            topic, _, fields = p["value"].partition(".")
            out.append((topic, [f for f in re.split(r"\.", fields) if f]))
        for key in ("topicToRender", "topicPath"):
            if key in cfg:
                out.append((cfg[key], []))
    return out


def message_class(type_name: str):
    pkg, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def reaches(cls, fields):
    """Whether the field chain exists on the message class (arrays as `x[:]`)."""
    for f in fields:
        if cls is None:
            return False
        name = f.split("[")[0]
        types = cls.get_fields_and_field_types()
        if name not in types:
            return False
        t = types[name]
        base = re.sub(r"^sequence<(.*)>$", r"\1", t).split("[")[0]
        if "/" in base:
            pkg, typ = base.split("/")
            cls = getattr(importlib.import_module(f"{pkg}.msg"), typ)
        else:
            cls = None
    return True


def test_the_layout_parses_and_shows_what_the_issue_asks():
    doc = layout()
    ids = panel_ids(doc["layout"])
    assert sorted(ids) == sorted(doc["configById"]), "every panel is placed, every placed panel configured"
    plots = {p["value"]: cfg for cfg in doc["configById"].values() for p in cfg.get("paths", [])}
    for v in ("/force/estimate.force", "/force/estimate.contact_radius", "/force/estimate.pressure"):
        assert v in plots, v
        assert plots[v]["xAxisVal"] == "timestamp"  # against time
    for p in (p for cfg in doc["configById"].values() for p in cfg.get("paths", [])):
        assert p["timestampMethod"] == "headerStamp"  # the input's stamp, live and in recordings
    kinds = {i.split("!")[0] for i in ids}
    assert {"Plot", "DiagnosticSummary", "DiagnosticStatusPanel", "RawMessages"} <= kinds
    raw = [cfg for i, cfg in doc["configById"].items() if i.startswith("RawMessages!")]
    assert [c["topicPath"] for c in raw] == ["/stiffness"]


@pytest.mark.timeout(60)
def test_every_topic_of_the_layout_is_published_by_the_node(start_node, peer):
    from diagnostic_msgs.msg import DiagnosticArray

    diagnostics = peer.collect(DiagnosticArray, "/diagnostics",
                               keep=lambda m: [(s.hardware_id, s.name) for s in m.status])
    start_node(None)
    want = {t for t, _ in message_paths(layout())}
    deadline = time.monotonic() + 20
    pubs = {}
    while time.monotonic() < deadline:
        try:
            pubs = dict(peer.node.get_publisher_names_and_types_by_node("bfp_force_node", "/"))
        except Exception:  # NodeNameNonExistentError until the node is in the graph
            pubs = {}
        if want <= set(pubs):
            break
        time.sleep(0.1)
    assert want <= set(pubs), (want - set(pubs), pubs)
    for topic, fields in message_paths(layout()):
        (type_name,) = pubs[topic]
        assert reaches(message_class(type_name), fields), (topic, fields, type_name)
    # The status panel opens on the node's own status.
    (status,) = [c for i, c in layout()["configById"].items() if i.startswith("DiagnosticStatusPanel!")]
    chosen = (status["selectedHardwareId"], status["selectedName"])
    diagnostics.wait_for(lambda items: any(chosen in x for x in items), 10, f"a status {chosen}")
    peer.destroy(diagnostics)
