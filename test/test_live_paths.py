"""`para-sim live` with paths rcl would reinterpret: everything lands where it was asked, nothing beside it.

rcl reads a node's `-p name:=value` as YAML, where ` #` starts a comment: `--out "DIR/run #1"` once
put the bag in `DIR/run/` and a config named `drop #2.yaml` recorded to `out/drop` (issue 33 item 2).
"""

import os
import subprocess
import sys
import time

from conftest import ROOT, run_cli, write_params

STICK = {"aircraft.speed": 100.0, "aircraft.altitude": 120.0, "stick.masses": [90.0, 120.0], "stick.queues": 1,
         "publish_rate_hz": 50.0, "real_time_factor": 4.0}


def test_an_out_and_a_config_with_a_hash_in_their_names_keep_every_file_inside(tmp_path):
    where = tmp_path / "cfg"
    where.mkdir()
    cfg = write_params(where / "drop #2.yaml", **STICK)
    out = tmp_path / "run #1"
    r = run_cli("live", "--config", str(cfg), "--out", str(out))
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert (out / "drop #2" / "metadata.yaml").is_file() and (out / "drop #2" / "drop #2_0.mcap").is_file()
    assert (out / "summary.md").is_file() and (out / "logs" / "monitor.json").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cfg", "run #1"]  # no "run" beside it
    assert sorted(p.name for p in out.iterdir()) == [".para-sim.lock", "drop #2", "logs", "summary.md"]
    assert "every published message recorded" in r.stdout


def test_a_second_live_run_into_the_same_out_is_refused_and_the_first_keeps_everything(tmp_path):
    # the second, on another domain, deleted the first's bag mid-recording and overwrote its summary
    # (issue 33 item 3): an --out is held by one run
    cfg = write_params(tmp_path / "stick.yaml", **{**STICK, "aircraft.altitude": 300.0})
    out = tmp_path / "out"
    first = subprocess.Popen([sys.executable, "-m", "para_sim_ros", "live", "--config", str(cfg), "--out", str(out)],
                             cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=os.environ.copy())
    try:
        deadline = time.monotonic() + 120
        while not (out / "logs" / "recorder.json").exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        env = {**os.environ, "ROS_DOMAIN_ID": str((int(os.environ["ROS_DOMAIN_ID"]) + 101) % 230)}
        second = subprocess.run([sys.executable, "-m", "para_sim_ros", "live", "--config", str(cfg), "--out", str(out)],
                                cwd=ROOT, capture_output=True, text=True, env=env, timeout=120)
        assert second.returncode == 2, second.stderr
        lines = second.stderr.strip().splitlines()
        assert len(lines) == 1 and "--out" in lines[0] and "in use by another para-sim run" in lines[0]
        stdout, stderr = first.communicate(timeout=300)
    finally:
        first.kill()
    assert first.returncode == 0, stdout[-2000:] + stderr[-2000:]
    assert "every published message recorded" in stdout and (out / "stick" / "metadata.yaml").is_file()


def test_a_taken_foxglove_port_is_refused_before_anything_starts(tmp_path):
    import socket

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        r = run_cli("live", "--config", str(write_params(tmp_path / "s.yaml", **STICK)), "--out", str(tmp_path / "o"),
                    "--foxglove", str(port))
    assert r.returncode == 2 and "--foxglove" in r.stderr and str(port) in r.stderr, r.stderr
    assert not (tmp_path / "o").exists()  # nothing started, nothing written


def _live_killing(tmp_path, victim):
    """`para-sim live` of a drop whose `victim` node is killed (SIGKILL) once the drop runs: (result, out)."""
    import psutil

    cfg = write_params(tmp_path / "stick.yaml", **{**STICK, "aircraft.altitude": 400.0, "real_time_factor": 2.0})
    out = tmp_path / "out"
    live = subprocess.Popen([sys.executable, "-m", "para_sim_ros", "live", "--config", str(cfg), "--out", str(out)],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=os.environ.copy())
    try:
        deadline = time.monotonic() + 120
        status = out / "logs" / "simulator.json"
        while time.monotonic() < deadline and not (status.exists() and '"running"' in status.read_text()):
            time.sleep(0.2)
        node = next(p for p in psutil.Process(live.pid).children(recursive=True)
                    if any(part.endswith(f"/{victim}") for part in p.cmdline()))
        node.kill()
        stdout, stderr = live.communicate(timeout=300)
    finally:
        live.kill()
    return live.returncode, stdout, stderr, out


def test_a_node_killed_mid_drop_leaves_a_summary_that_names_it(tmp_path):
    # kill -9 of the monitor mid-drop: exit 1, "monitor exited early", no summary.md (issue 33 item 4)
    code, stdout, stderr, out = _live_killing(tmp_path, "monitor")
    assert code == 3, stdout[-1500:] + stderr[-1500:]
    summary = (out / "summary.md").read_text()
    assert "**The monitor died mid-drop**" in summary and "NOT JUDGED" in summary
    assert "the monitor died mid-drop" in stdout and "Traceback" not in stderr
    assert (out / "stick" / "metadata.yaml").is_file()  # the recorder finished its file


def test_a_recorder_killed_mid_drop_leaves_a_summary_and_its_chunks_are_checked(tmp_path):
    code, stdout, stderr, out = _live_killing(tmp_path, "recorder")
    assert code == 3, stdout[-1500:] + stderr[-1500:]
    summary = (out / "summary.md").read_text()
    assert "**The recorder died mid-drop**" in summary and "read up to its last complete chunk" in summary
    assert "Traceback" not in stderr
