"""The Foxglove layout of a drop (config/foxglove_layout.json), built with foxglove-sdk's layout types.

One layout for the live viewer and for a recorded bag (the same topic names): a 3-D view of
the map frame with the stick's markers, its poses and the TF frames (aircraft, jumpers, drop
zone, release point); a plot of the monitor's deepest breach each tick against its Eq. 6
distance (airdrop/closest_breach); the warnings and the nodes' diagnostics. Written out by
`python -m para_sim_ros.ros.layout FILE`; test_layout checks the committed file is this.

The file is in the form the Foxglove app's (and Lichtblick's) *Import from file* reads, an
exported layout: ``configById`` (each panel's config under "<panel type>!<id>", its title as
``foxglovePanelTitle``), ``layout`` (react-mosaic's binary tree of splits: first, second,
direction, splitPercentage), ``globalVariables``, ``userNodes``, ``playbackConfig``. The SDK
writes its own form (``{"version", "content"}``: n-ary splits with proportions), which
``app_layout`` converts, renaming the panel types the app calls otherwise.
"""

from __future__ import annotations

import json
import sys
from typing import Any

import foxglove.layouts as fl

from para_sim_ros.ros.messages import CLOSEST_BREACH_FIELDS, FRAME
from para_sim_ros.ros.topics import CLOSEST_BREACH, DIAGNOSTICS, DROP_ZONE_FRAME, MARKERS, POSES, SCENARIO, WARNINGS

#: Camera distance from the drop zone, m: a 1,000 m exit and the stick's spread in view.
CAMERA_DISTANCE = 1500.0


def _topic(name: str) -> str:
    """A drop topic as a root-namespace drop publishes it."""
    return f"/{name}"


def drop_layout() -> fl.Layout:
    """The layout: 3-D view (two thirds) beside the closest-breach plot, the warnings and the diagnostics."""
    series = [fl.PlotSeries(value=f"{_topic(CLOSEST_BREACH)}.data[{k}]", id=name, timestamp_method="receiveTime")
              for k, name in enumerate(CLOSEST_BREACH_FIELDS[:3])]
    three_d = fl.ThreeDeePanel(title="The drop (map frame, ENU)", config=fl.ThreeDeeConfig(
        fixed_frame=FRAME, follow_tf=DROP_ZONE_FRAME, follow_mode="follow-none",
        camera_state=fl.ThreeDeeCameraState(distance=CAMERA_DISTANCE, perspective=True, phi=60.0, theta_offset=45.0),
        topics={_topic(MARKERS): fl.BaseRendererRosMarkerTopicSettings(visible=True),
                _topic(POSES): fl.BaseRendererPosesTopicSettings(visible=True, type="arrow")},
        layers={"grid": fl.BaseRendererGridLayerSettings(visible=True)}))
    plot = fl.PlotPanel(title="Deepest breach: separation and clearance against Eq. 6 (m)", config=fl.PlotConfig(
        paths=series, show_legend=True, legend_display="top", x_axis_val="timestamp"))
    side = fl.SplitContainer(direction="column", items=[
        fl.SplitItem(proportion=2, content=plot),
        fl.SplitItem(proportion=2, content=fl.DiagnosticsSummaryPanel(
            title="Pair warnings", config=fl.DiagnosticsSummaryConfig(topic_to_render=_topic(WARNINGS),
                                                                      sort_by_level=True))),
        fl.SplitItem(proportion=1, content=fl.DiagnosticsSummaryPanel(
            title="Node health", config=fl.DiagnosticsSummaryConfig(topic_to_render=_topic(DIAGNOSTICS)))),
        fl.SplitItem(proportion=1, content=fl.RawMessagesPanel(
            title="Scenario", config=fl.RawMessagesConfig(topic_path=f"{_topic(SCENARIO)}.data"))),
    ])
    return fl.Layout(content=fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=2, content=three_d), fl.SplitItem(proportion=1, content=side)]))


#: The SDK's panel types under the names the app's panel registry gives them.
APP_PANEL_TYPES = {"ThreeDee": "3D", "DiagnosticsSummary": "DiagnosticSummary"}


def app_layout(sdk: dict[str, Any]) -> dict[str, Any]:
    """An SDK layout document ({"version", "content"}) as the app exports one (see the module docstring)."""
    config_by_id: dict[str, Any] = {}
    count: dict[str, int] = {}

    def node(item: dict[str, Any]) -> Any:
        if item["type"] == "panel":
            kind = APP_PANEL_TYPES.get(item["panelType"], item["panelType"])
            count[kind] = count.get(kind, 0) + 1
            pid = f"{kind}!drop{count[kind]}"
            config_by_id[pid] = {**item["config"], "foxglovePanelTitle": item.get("title", "")}
            return pid
        parts = item["items"]
        weights = [float(p["proportion"]) for p in parts]
        first = node(parts[0]["content"])
        if len(parts) == 1:
            return first
        rest = {"type": "split", "direction": item["direction"], "items": parts[1:]}
        return {"first": first, "second": node(rest), "direction": item["direction"],
                "splitPercentage": round(100.0 * weights[0] / sum(weights), 4)}

    tree = node(sdk["content"])
    return {"configById": config_by_id, "globalVariables": {}, "userNodes": {}, "playbackConfig": {"speed": 1.0},
            "layout": tree}


def layout_json() -> str:
    """The layout as the committed file holds it: the app's export form, indented, a trailing newline."""
    return json.dumps(app_layout(json.loads(drop_layout().to_json())), indent=2) + "\n"


if __name__ == "__main__":
    from para_sim_ros.fileio import atomic_write_text

    atomic_write_text(sys.argv[1], layout_json())
