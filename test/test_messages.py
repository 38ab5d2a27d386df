"""The stick messages serialised by numpy (ros/serialised.py): every kind decodes as rclpy's own, exactly."""

import numpy as np
import pytest
from geometry_msgs.msg import Point, Pose, PoseArray, Quaternion
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import MultiDOFJointTrajectory
from visualization_msgs.msg import Marker, MarkerArray

from para_sim_ros.physics.systems import x_axis
from para_sim_ros.ros import messages, serialised

RNG = np.random.default_rng(11)


def random_stick(n):
    position = RNG.normal(0.0, 100.0, (3, n))
    direction = RNG.normal(0.0, 1.0, (3, n))
    direction /= np.linalg.norm(direction, axis=0)
    return position, direction, RNG.uniform(-np.pi, np.pi, n)


@pytest.mark.parametrize("n", [0, 1, 2, 7, 1000])
def test_pose_array_decodes_as_rclpy_would_have_written_it(n):
    position, direction, yaw = random_stick(n)
    msg = deserialize_message(serialised.pose_array_cdr(12.345, position, direction, yaw), PoseArray)
    assert msg.header.frame_id == "map" and (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 345000000)
    assert len(msg.poses) == n
    for k, p in enumerate(msg.poses):
        q = messages.path_orientation(direction[:, k], yaw[k])
        assert (p.position.x, p.position.y, p.position.z) == tuple(position[:, k])
        assert (p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w) == (q.x, q.y, q.z, q.w)
        assert np.allclose(x_axis(q.x, q.y, q.z, q.w), direction[:, k], atol=1e-12)  # along the path


@pytest.mark.parametrize("n", [0, 1, 250])
def test_twists_carry_the_ids_and_velocities_in_exit_order(n):
    ids = [f"j{k:03d}" for k in range(n)]
    velocity = RNG.normal(0.0, 30.0, (3, n))
    msg = deserialize_message(serialised.twists_cdr(4.5, ids, velocity), MultiDOFJointTrajectory)
    assert list(msg.joint_names) == ids and len(msg.points) == 1 and not msg.points[0].transforms
    got = np.array([[v.linear.x, v.linear.y, v.linear.z] for v in msg.points[0].velocities]).reshape(-1, 3)
    assert np.array_equal(got, velocity.T)
    assert all(v.angular.x == v.angular.y == v.angular.z == 0.0 for v in msg.points[0].velocities)


@pytest.mark.parametrize("n", [0, 1, 3, 250])
def test_deployment_carries_each_systems_trailing_length_then_canopy_radius_as_rclpy_writes_it(n):
    from rosbags.typesys import Stores, get_typestore

    from para_sim_ros.recording import cdr

    ids = [f"j{k:03d}" for k in range(n)]
    segment, radius = RNG.uniform(0.0, 14.0, n), RNG.uniform(0.0, 5.0, n)
    data = serialised.deployment_cdr(7.25, ids, segment, radius)
    msg = deserialize_message(data, JointState)
    assert list(msg.name) == [f"{i}/trailing" for i in ids] + [f"{i}/canopy" for i in ids]
    assert np.array_equal(np.array(msg.position), np.concatenate([segment, radius]))
    assert not msg.velocity and not msg.effort and (msg.header.stamp.sec, msg.header.stamp.nanosec) == (7, 250000000)
    # as long as rclpy's own bytes less the 8 it leaves past the last field (its padding bytes are
    # uninitialised: not compared); a strict reader takes them as they are
    assert len(serialize_message(msg)) - len(data) == cdr.JOINT_STATE_SLACK
    store = get_typestore(Stores.ROS2_JAZZY)
    assert np.array_equal(store.deserialize_cdr(data, "sensor_msgs/msg/JointState").position, msg.position)
    t, names, position = cdr.JointPositions()(data)
    assert t == 7.25 and names == list(msg.name) and np.array_equal(position, msg.position)


def test_markers_group_canopies_by_size_and_keep_every_point():
    n = 40
    jumper, canopy = RNG.normal(0.0, 50.0, (3, n)), RNG.normal(0.0, 50.0, (3, n))
    diameter = np.where(np.arange(n) % 3 == 0, 8.19, np.where(np.arange(n) % 3 == 1, 2.04, 0.0))
    msg = deserialize_message(serialised.stick_markers_cdr(7.0, jumper, canopy, diameter), MarkerArray)
    kinds = [(m.ns, m.type, m.action) for m in msg.markers]
    assert kinds[0][2] == Marker.DELETEALL
    assert kinds[1:3] == [("jumpers", Marker.SPHERE_LIST, Marker.ADD), ("lines", Marker.LINE_LIST, Marker.ADD)]
    assert np.array_equal([[p.x, p.y, p.z] for p in msg.markers[1].points], jumper.T)
    lines = np.array([[p.x, p.y, p.z] for p in msg.markers[2].points])
    assert np.array_equal(lines[0::2], jumper.T) and np.array_equal(lines[1::2], canopy.T)
    sizes = sorted(m.scale.x for m in msg.markers[3:])
    assert sizes == pytest.approx([0.3, 2.0, 8.2])  # rounded to 0.1 m, at least 0.3 m
    got = sorted(tuple(p.x for p in [q]) + (q.y, q.z) for m in msg.markers[3:] for q in m.points)
    assert got == sorted(map(tuple, canopy.T))  # every canopy once


def test_splice_finds_the_count_by_layout_not_by_a_padding_word_that_reads_one():
    # rclpy leaves CDR padding uninitialised: the word before a PoseArray's first double is padding,
    # and when it happened to read 1 the count used to be written there (a 1-pose array came out).
    mark = serialised._sentinel(0, 7)
    pose = Pose(position=Point(x=mark[0], y=mark[1], z=mark[2]),
                orientation=Quaternion(x=mark[3], y=mark[4], z=mark[5], w=mark[6]))
    one = bytearray(serialize_message(PoseArray(header=messages.header(1.0), poses=[pose])))
    two = serialize_message(PoseArray(header=messages.header(1.0), poses=[pose, pose]))
    i = one.index(mark.astype("<f8").tobytes())
    assert one[i - 8:i - 4] == b"\x01\x00\x00\x00"  # the count; the word after it is padding
    one[i - 4:i] = b"\x01\x00\x00\x00"  # padding that reads 1, as it can in a real process
    rows = np.arange(35.0).reshape(5, 7)
    msg = deserialize_message(serialised.splice(bytes(one), two, [rows]), PoseArray)
    assert len(msg.poses) == 5 and msg.poses[4].orientation.w == 34.0


@pytest.mark.parametrize("n", [0, 1, 2, 3, 9, 10, 99, 100, 1000])
def test_tf_message_decodes_as_rclpy_reads_it(n):
    # Child ids of every length the stick's naming makes (j01 ... j1000) shift the doubles' CDR
    # alignment from one transform to the next: each must land where rclpy reads it.
    from tf2_msgs.msg import TFMessage

    ids = ["aircraft"] + [f"j{k + 1:02d}" for k in range(n)]
    builder = serialised.TransformsCdr("map", ids)
    rng = np.random.default_rng(n)
    pos, rot = rng.normal(size=(3, len(ids))), rng.normal(size=(len(ids), 4))
    for t in (0.0, 12.345, 3601.999999999):
        msg = deserialize_message(builder.message(t, pos, rot), TFMessage)
        st = messages.stamp(t)
        assert [tf.child_frame_id for tf in msg.transforms] == ids
        for k, tf in enumerate(msg.transforms):
            assert tf.header.frame_id == "map" and (tf.header.stamp.sec, tf.header.stamp.nanosec) == (st.sec, st.nanosec)
            tr, q = tf.transform.translation, tf.transform.rotation
            assert (tr.x, tr.y, tr.z) == tuple(pos[:, k]) and (q.x, q.y, q.z, q.w) == tuple(rot[k])
    # and the same bytes rclpy would write, but for padding (rclpy leaves it uninitialised)
    again = serialize_message(deserialize_message(builder.message(1.5, pos, rot), TFMessage))
    assert len(again) == len(builder.message(1.5, pos, rot))


def test_a_stick_message_serialised_once_per_shape_carries_each_ticks_own_stamp():
    # The templates are serialised once per shape with a marked stamp and re-stamped every tick:
    # each message of a run of ticks decodes with its own stamp and its own rows, for every kind,
    # and the canopy groups changing between ticks give a new template, not a stale one.
    rng = np.random.default_rng(7)
    ids = [f"a1j{k:02d}" for k in range(1, 13)]
    serialised._templates.clear()
    for k, t in enumerate([0.0, 0.02, 1.999999999, 3600.5, 0.02]):
        pos, vel = rng.normal(size=(3, 12)), rng.normal(size=(3, 12))
        direction = pos / np.linalg.norm(pos, axis=0)
        diameter = np.full(12, 11.7) if k % 2 else np.round(rng.uniform(0.3, 11.7, 12), 1)
        st = messages.stamp(t)
        poses = deserialize_message(serialised.pose_array_cdr(t, pos, direction, np.zeros(12)), PoseArray)
        twists = deserialize_message(serialised.twists_cdr(t, ids, vel), MultiDOFJointTrajectory)
        marks = deserialize_message(serialised.stick_markers_cdr(t, pos, pos + 1.0, diameter), MarkerArray)
        for h in [poses.header, twists.header, *(m.header for m in marks.markers)]:
            assert (h.stamp.sec, h.stamp.nanosec, h.frame_id) == (st.sec, st.nanosec, "map")
        assert [p.position.x for p in poses.poses] == pos[0].tolist()
        assert [v.linear.z for v in twists.points[0].velocities] == vel[2].tolist()
        assert sorted(m.scale.x for m in marks.markers if m.ns == "canopies") == sorted(
            float(d) for d in np.unique(np.round(np.maximum(diameter, 0.3), 1)))
    # serialised once per shape: poses and twists once each, the markers once per canopy grouping
    # (the odd ticks share one: every canopy full), not once per tick
    assert len(serialised._templates) == 2 + 1 + 3


@pytest.mark.parametrize("n", [0, 1, 3, 40])
def test_statuses_written_as_cdr_decode_as_the_messages_rclpy_makes(n):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    items = [(DiagnosticStatus.WARN if k % 2 else DiagnosticStatus.OK, f"airdrop/pair/j{k:02d}-j{k + 1:02d}",
              f"j{k:02d} {RNG.normal():.2f} m, Ü" * (k % 3), [("leader", f"j{k:02d}"), ("separation_m", RNG.normal()),
                                                         ("threshold_m", float("nan")), ("phase", "x" * (k % 5))])
             for k in range(n)]
    writer = serialised.StatusesCdr()
    for t in (12.34, 0.0):  # twice: the cached strings are reused at their own alignment only
        got = deserialize_message(writer.message(t, items), DiagnosticArray)
        want = DiagnosticArray(header=messages.header(t),
                               status=[messages.status(lv, nm, tx, **dict(kv)) for lv, nm, tx, kv in items])
        assert got == want
