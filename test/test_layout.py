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
