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


def _refused(tmp_path, name, path):
    node = _node(name, path)
    try:
        with pytest.raises(ConfigError, match=PARAMETER) as err:
            StatusFile(node)
        return str(err.value)
    finally:
        node.destroy_node()


def test_a_status_file_replaces_only_the_nodes_own_previous_document(ros_context, tmp_path):
    import os

    own = tmp_path / "probe.json"
    node = _node("probe", own)
    try:
        StatusFile(node).write("finished", n=1)
    finally:
        node.destroy_node()
    node = _node("probe", own)  # its own previous document: replaced
    try:
        StatusFile(node).write("running")
        assert read_status(own)["state"] == "running"
    finally:
        node.destroy_node()
    # anything else is left as it was, and the node does not start
    secret = tmp_path / "notes.txt"
    secret.write_text("root:*:19000:0:99999:7:::\n")
    other = tmp_path / "other.json"
    other.write_text(json.dumps({"node": "simulator", "state": "finished"}))  # another node's
    params = tmp_path / "params.yaml"
    params.write_text("/**:\n  ros__parameters:\n    stick: {masses: [90.0]}\n")
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    link = tmp_path / "link.json"
    link.symlink_to(own)
    for path in (secret, other, params, fifo, link, tmp_path, own / "under_a_file.json"):
        before = path.read_bytes() if path.is_file() and not path.is_symlink() else None
        message = _refused(tmp_path, "probe", path)
        assert str(path) in message and "root:" not in message
        if before is not None:
            assert path.read_bytes() == before
    assert fifo.exists() and link.is_symlink() and read_status(own)["state"] == "running"
    # a folder it cannot write in (/proc) is refused before the node starts, not a traceback at its end
    assert "cannot write" in _refused(tmp_path, "probe", "/proc/para_sim_status.json")
    assert not list(tmp_path.glob(".*probe"))  # the probe leaves nothing behind
