"""recording/cdr.py: the stick's bulk messages read from their CDR bytes as rclpy and mcap-ros2 read them."""

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseArray, Transform, Twist, Vector3
from rclpy.serialization import serialize_message
from test_messages import random_stick
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from para_sim_ros.recording import cdr
from para_sim_ros.ros import messages, serialised

RNG = np.random.default_rng(5)


@pytest.mark.parametrize("frame", ["", "m", "map", "mapx", "a_long_frame_name"])
@pytest.mark.parametrize("n", [0, 3])
def test_a_pose_array_reads_as_rclpy_writes_it(frame, n):
    position, direction, yaw = random_stick(n)
    msg = PoseArray(header=messages.header(3.25))
    msg.header.frame_id = frame
    msg.poses = [messages.pose(position[:, k], direction[:, k], yaw[k]) for k in range(n)]
    t, rows = cdr.pose_array(serialize_message(msg))
    assert t == pytest.approx(3.25, abs=1e-12) and rows.shape == (n, 7)
    assert np.array_equal(rows[:, :3], position.T)
    assert [tuple(r) for r in rows[:, 3:]] == [(p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w)
                                                for p in msg.poses]


def test_a_big_endian_pose_array_reads_and_a_cut_or_padded_one_is_refused():
    # A big-endian PoseArray, written field by field: stamp 2 s + 5 ns, frame "map", one pose.
    body = (np.array([2], ">i4").tobytes() + np.array([5, 4], ">u4").tobytes() + b"map\x00"
            + np.array([1], ">u4").tobytes() + b"\x00" * 4 + np.arange(1.0, 8.0).astype(">f8").tobytes())
    t, rows = cdr.pose_array(b"\x00\x00\x00\x00" + body)
    assert t == pytest.approx(2.000000005) and rows.tolist() == [[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]]
    good = serialised.pose_array_cdr(1.0, *random_stick(4))
    with pytest.raises(ValueError, match="cut short"):
        cdr.pose_array(good[:-8])
    with pytest.raises(ValueError, match="left over"):
        cdr.pose_array(good + b"\x00" * 8)
    with pytest.raises(ValueError, match="not a CDR"):
        cdr.pose_array(b'{"poses": []}')


def _trajectory(t, names, points, frame="map"):
    msg = MultiDOFJointTrajectory(header=messages.header(t), joint_names=names)
    msg.header.frame_id = frame
    for velocities, transforms in points:
        msg.points.append(MultiDOFJointTrajectoryPoint(
            transforms=[Transform(translation=Vector3(x=x, y=x + 1, z=x + 2)) for x in transforms],
            velocities=[Twist(linear=Vector3(x=v[0], y=v[1], z=v[2]), angular=Vector3(x=v[3], y=v[4], z=v[5]))
                        for v in velocities],
            accelerations=[Twist()] * len(velocities)))
    return serialize_message(msg)


def test_joint_velocities_read_the_first_points_twists_and_keep_the_names_only_while_they_are_the_same():
    read = cdr.JointVelocities()
    v = RNG.normal(0.0, 10.0, (3, 6))
    t, names, got = read(_trajectory(1.5, ["j01", "j02", "j003"], [(v, [0.5]), (v[:1] * 2, [])]))
    assert t == 1.5 and names == ["j01", "j02", "j003"] and np.array_equal(got, v)
    again = read(_trajectory(1.52, ["j01", "j02", "j003"], [(v, [])]))[1]
    assert again is names  # the same block of names: the same list, not read again
    other = read(_trajectory(1.54, ["j01", "j02", "j004"], [(v, [])]))[1]
    assert other == ["j01", "j02", "j004"] and other is not names  # other names: read, not the cached list
    # the same bytes after a frame of another length (another alignment) are read, not taken as the same
    shifted = read(_trajectory(1.56, ["j01", "j02", "j004"], [(v, [])], frame="mapx"))[1]
    assert shifted == ["j01", "j02", "j004"] and shifted is not other
    t, names, got = read(_trajectory(2.0, ["a"], []))
    assert names == ["a"] and got.shape == (0, 6)
    whole = serialised.twists_cdr(3.0, ["j01", "j02"], np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]]))
    assert np.array_equal(read(whole)[2][:, :3], [[1.0, 3.0, 5.0], [2.0, 4.0, 6.0]])  # the simulator's own
    with pytest.raises(ValueError, match="cut short"):
        read(whole[:-12])


def test_a_diagnostic_array_reads_levels_names_and_values():
    arr = DiagnosticArray(header=messages.header(7.125))
    arr.status = [DiagnosticStatus(level=b"\x01", name="airdrop/pair/j01-j02", message="close", hardware_id="hw",
                                   values=[KeyValue(key="leader", value="j01"), KeyValue(key="follower", value="j02"),
                                           KeyValue(key="leader", value="j03")]),
                  DiagnosticStatus(level=b"\x00", name="ok", message="", values=[])]
    t, statuses = cdr.diagnostic_array(serialize_message(arr))
    assert t == 7.125 and statuses == [(1, "airdrop/pair/j01-j02", {"leader": "j03", "follower": "j02"}),
                                       (0, "ok", {})]
    data = serialize_message(arr)
    with pytest.raises(ValueError, match="cut short"):
        cdr.diagnostic_array(data[:40])
