"""Start-up failures of the nodes: every malformed argument, parameter file or value is one line, exit 2."""

from __future__ import annotations

import os
import subprocess

import pytest
from conftest import executable


def _run(name: str, *ros_args: str, timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run([executable(name), "--ros-args", *ros_args], capture_output=True, text=True,
                          timeout=timeout, env=os.environ.copy())


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("startup")
    binary = tmp / "binary.yaml"
    binary.write_bytes(bytes(range(256)) * 8)
    (tmp / "dir.mcap").mkdir()
    (tmp / "full").mkdir()
    (tmp / "full" / "old.mcap").write_bytes(b"x")
    return tmp, binary


@pytest.mark.parametrize(("name", "args", "needle"), [
    ("simulator", ["-p"], "bad command line"),
    ("simulator", ["-p", ":="], "bad command line"),
    ("simulator", ["--params-file", "/nonexistent/params.yaml"], "bad command line"),
    ("simulator", ["--params-file", "BINARY"], "bad"),
    ("simulator", ["-p", "stick.masses:=[90.0, 'a']"], "bad"),
    ("simulator", ["-p", "publish_rate_hz:=1e-300"], "publish_rate_hz"),
    ("simulator", ["-p", "physics.dt:=1e-300"], "physics.dt"),
    ("monitor", ["-p", "monitor.stale_after_s:=-1.0"], "monitor.stale_after_s"),
    ("recorder", ["-p", "output:=DIR"], "output"),
    ("recorder", ["-p", "output:=/proc/1/nope/bag"], "output"),
    ("recorder", ["-p", "output:=FULL"], "not an empty directory"),
    ("recorder", ["-p", "topics:=['(']"], "topics[0]"),
    ("recorder", ["-p", "topics:=5"], "topics"),
])
def test_bad_startup_input_is_one_line_and_exit_2(files, name, args, needle):
    tmp, binary = files
    args = [str(binary) if a == "BINARY" else a.replace("DIR", str(tmp / "dir.mcap")).replace("FULL", str(tmp / "full")) for a in args]
    r = _run(name, *args)
    text = (r.stdout + r.stderr).strip()
    assert r.returncode == 2, text
    assert "Traceback" not in text, text
    errors = [line for line in text.splitlines() if "ERROR" in line or "error" in line.lower()]
    assert len(errors) >= 1 and needle in text, text
    assert len(text.splitlines()) <= 2, text  # one line (rcl may echo its own once)
