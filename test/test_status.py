"""ros/status.py: a node's status file, written whole, read back as it was meant."""

import json
import math

import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter

from para_sim_ros.errors import ConfigError
from para_sim_ros.ros.status import PARAMETER, StatusFile, read_status


def _node(name, path=None):
    overrides = [] if path is None else [Parameter(PARAMETER, value=str(path))]
    return Node(name, parameter_overrides=overrides)


def test_states_accumulate_their_times_and_fields_and_nan_is_null(ros_context, tmp_path):
    path = tmp_path / "logs" / "probe.json"  # its folder appears with it
    node = _node("probe", path)
    try:
        status = StatusFile(node)
        assert read_status(path) == {}  # nothing written yet
        status.write("recording", topics=["/a"])
        first = read_status(path)
        assert first["node"] == "probe" and first["state"] == "recording" and first["topics"] == ["/a"]
        status.write("recording", topics=["/a", "/b"])  # the same state keeps its first time
        status.write("finished", recorded={"/a": 3}, latency_ms={"p95": math.nan, "p50": 1.5})
        doc = read_status(path)
        assert doc["state"] == "finished" and doc["topics"] == ["/a", "/b"] and doc["recorded"] == {"/a": 3}
        assert doc["since"]["recording"] == first["since"]["recording"] <= doc["since"]["finished"]
        assert doc["latency_ms"] == {"p50": 1.5, "p95": None}
        json.loads(path.read_text(), parse_constant=lambda c: (_ for _ in ()).throw(ValueError(c)))  # strict JSON
        assert [p.name for p in path.parent.iterdir()] == ["probe.json"]  # no temporary file left beside it
    finally:
        node.destroy_node()


def test_without_the_parameter_nothing_is_written(ros_context, tmp_path):
    node = _node("quiet")
    try:
        status = StatusFile(node)
        status.write("finished", published={"/x": 1})
        assert status.path is None and list(tmp_path.iterdir()) == []
    finally:
        node.destroy_node()


def test_a_status_file_that_is_not_a_path_names_the_parameter(ros_context):
    node = Node("bad", parameter_overrides=[Parameter(PARAMETER, value=5)])
    try:
        with pytest.raises(ConfigError, match=PARAMETER):
            StatusFile(node)
    finally:
        node.destroy_node()
