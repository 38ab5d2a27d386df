"""The recorder under SIGINT (a finished, indexed file) and SIGKILL (all but the open chunk readable)."""

import signal
import time

import numpy as np
import pytest
from conftest import NodeProcess, write_params
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader

from para_sim_ros.recording.reader import RecordingError, read
from para_sim_ros.recording.writer import CHUNK_SIZE

STICK = {"aircraft.speed": 100.0, "aircraft.altitude": 1000.0, "stick.masses": [90.0, 90.0],
         "publish_rate_hz": 50.0, "real_time_factor": 2.0, "wait_for_subscribers": 1, "wait_timeout": 30.0}


def _record(tmp_path, sig):
    cfg = write_params(tmp_path / "stick.yaml", **STICK)
    bag = tmp_path / "rec"
    out = bag / "rec_0.mcap"  # a rosbag2 bag directory: <dir>/<dir>_0.mcap, metadata.yaml once finished
    rec = NodeProcess("recorder", "--ros-args", "-p", f"output:={bag}", log_dir=tmp_path)
    sim = NodeProcess("simulator", "--ros-args", "--params-file", str(cfg), log_dir=tmp_path)
    try:
        # Wait for a file state, not for wall time: four chunks' worth of bytes on disk (compressed) hold a
        # few hundred ticks of the drop, however busy the machine is (the drop lasts ~2 min).
        deadline = time.monotonic() + 150
        while time.monotonic() < deadline and not (out.exists() and out.stat().st_size >= 4 * CHUNK_SIZE):
            assert rec.proc.poll() is None and sim.proc.poll() is None, rec.stderr() + sim.stderr()
            time.sleep(0.2)
        assert out.stat().st_size >= 4 * CHUNK_SIZE, "the recorder wrote less than four chunks in 150 s"
        rec.proc.send_signal(sig)
        code = rec.proc.wait(timeout=30)
    finally:
        sim.stop()
        rec.stop()
    return out, code


def _pose_stamps(msgs):
    return np.array([m.message.header.stamp.sec + m.message.header.stamp.nanosec * 1e-9
                     for m in msgs if m.topic == "/airdrop/j01/pose"])


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_sigint_and_sigterm_leave_a_finished_indexed_file(tmp_path, sig):
    out, code = _record(tmp_path, sig)
    assert code == 0
    assert (out.parent / "metadata.yaml").is_file()
    with out.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.chunk_indexes and summary.statistics.message_count > 100
    stamps = _pose_stamps(list(read(out)))
    assert stamps.size > 100 and np.allclose(np.diff(stamps), 2.0 / 50.0)


def test_sigkill_leaves_every_complete_chunk_readable(tmp_path):
    out, code = _record(tmp_path, signal.SIGKILL)
    assert code == -signal.SIGKILL
    assert not (out.parent / "metadata.yaml").exists()  # as rosbag2's: written when the bag is closed
    try:
        list(read(out))
        raise AssertionError("an unfinished file must be refused without --recover")
    except RecordingError as exc:
        assert "truncated" in str(exc)
    msgs = list(read(out, recover=True))
    stamps = _pose_stamps(msgs)
    assert stamps.size > 50
    assert stamps[0] == 0.0 and np.allclose(np.diff(stamps), 2.0 / 50.0)  # a contiguous prefix: nothing inside lost
    # What is lost is at most the open chunk, which never reached the file, and the record being
    # written when the kill came (between the writes of one record, or inside one write(), which
    # Linux may stop short at a fatal signal; seen once: a 262,144-byte file whose last complete
    # record ended at byte 258,913). So the file ends on a record boundary or inside its last
    # record, at most one chunk long (a chunk closes once past CHUNK_SIZE: one message more).
    consumed = 0
    with out.open("rb") as f:
        reader = StreamReader(f, skip_magic=False)
        try:
            for _ in reader.records:
                consumed = f.tell()
        except Exception:  # noqa: BLE001 - the end of an unfinished file
            pass
    assert consumed > 0 and out.stat().st_size - consumed < 2 * CHUNK_SIZE  # some records read; a chunk + a message
    assert sum(len(m.data) for m in msgs) > 64 * 1024
