"""The shipped Foxglove layout (config/foxglove_layout.json) is the one ros/layout.py builds, on the drop's topics."""

import json
import re

from para_sim_ros.ros import topics
from para_sim_ros.ros.layout import layout_json
from para_sim_ros.ros.messages import CLOSEST_BREACH_FIELDS


def _strings(node):
    if isinstance(node, dict):  # keys too: a 3-D panel's topics are keys
        for k, v in node.items():
            yield k
            yield from _strings(v)
    elif isinstance(node, list):
        for v in node:
            yield from _strings(v)
    elif isinstance(node, str):
        yield node


def test_the_committed_layout_is_the_generated_one(config_dir):
    assert (config_dir / "foxglove_layout.json").read_text() == layout_json(), \
        "regenerate it: python -m para_sim_ros.ros.layout config/foxglove_layout.json"


def test_every_topic_the_layout_names_is_one_the_drop_publishes(config_dir):
    doc = json.loads((config_dir / "foxglove_layout.json").read_text())
    published = {f"/{t}" for t in (topics.POSES, topics.MARKERS, topics.WARNINGS, topics.CLOSEST_BREACH,
                                   topics.DIAGNOSTICS, topics.SCENARIO, topics.TF, topics.TF_STATIC)}
    named = set()
    for text in _strings(doc):
        m = re.match(r"^(/[a-z_/]+?)(\.|$)", text)
        if m and text.startswith("/"):
            named.add(m.group(1))
            if text.startswith(f"/{topics.CLOSEST_BREACH}.data["):
                assert int(text.split("[")[1].rstrip("]")) < len(CLOSEST_BREACH_FIELDS)
    assert named and named <= published, named - published
    assert {"/airdrop/markers", "/airdrop/closest_breach", "/airdrop/interaction_warnings"} <= named
    frames = set(_strings(doc))
    assert {"map", topics.DROP_ZONE_FRAME} <= frames


def test_the_layout_is_in_the_apps_export_form_with_its_panel_types(config_dir):
    # What Foxglove's and Lichtblick's "Import from file" read: configById, a react-mosaic tree of
    # binary splits whose leaves are configById's keys, globalVariables; the app's panel type names.
    doc = json.loads((config_dir / "foxglove_layout.json").read_text())
    assert set(doc) == {"configById", "globalVariables", "userNodes", "playbackConfig", "layout"}
    app_types = {"3D", "Plot", "DiagnosticSummary", "RawMessages"}
    leaves = []

    def walk(node):
        if isinstance(node, str):
            leaves.append(node)
            return
        assert set(node) == {"first", "second", "direction", "splitPercentage"}, node
        assert node["direction"] in ("row", "column") and 0.0 < node["splitPercentage"] < 100.0
        walk(node["first"])
        walk(node["second"])

    walk(doc["layout"])
    assert sorted(leaves) == sorted(doc["configById"]) and len(leaves) == 5
    assert {pid.split("!")[0] for pid in leaves} == app_types
    assert all(cfg["foxglovePanelTitle"] for cfg in doc["configById"].values())
    three_d = next(cfg for pid, cfg in doc["configById"].items() if pid.startswith("3D!"))
    assert three_d["followTf"] == topics.DROP_ZONE_FRAME and "/airdrop/markers" in three_d["topics"]
    top = doc["layout"]
    assert top["direction"] == "row" and top["first"].startswith("3D!") and abs(top["splitPercentage"] - 66.6667) < 1e-3
