"""Test session setup: DDS on loopback only, a domain id of this session's own."""

from __future__ import annotations

import os
import sys
from pathlib import Path

# Before anything can import rclpy: Fast DDS must not multicast onto the network, and
# concurrent test sessions on this machine must not see each other.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["ROS_DOMAIN_ID"] = str(100 + os.getpid() % 100)
os.environ.setdefault("MPLBACKEND", "Agg")

import pytest  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config"


@pytest.fixture(scope="session")
def config_dir() -> Path:
    """The repo's config/ folder."""
    return CONFIG


def run_cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:  # noqa: F821
    """Run `python -m para_sim_ros ...` as a user would; capture its output."""
    import subprocess

    return subprocess.run([sys.executable, "-m", "para_sim_ros", *args], capture_output=True, text=True,
                          cwd=cwd or ROOT, timeout=600, env=os.environ.copy())


BIN = Path(sys.executable).parent


def executable(name: str) -> str:
    """Path of an installed console script (the package is installed into this venv)."""
    path = BIN / name
    if not path.exists():
        raise FileNotFoundError(f"{path} is not installed: run `make test`, which installs the package")
    return str(path)


@pytest.fixture(scope="session")
def ros_context():
    """An rclpy context for the test process (DDS on loopback, the session's domain id)."""
    import rclpy

    rclpy.init()
    yield
    rclpy.try_shutdown()


def write_params(path: Path, **values: object) -> Path:
    """A ROS 2 parameter file (flat dotted names under /**) for a test."""
    import yaml

    path.write_text(yaml.safe_dump({"/**": {"ros__parameters": values}}, default_flow_style=False))
    return path


class NodeProcess:
    """An installed node run as a subprocess, its output captured to files."""

    def __init__(self, name: str, *args: str, log_dir: Path) -> None:
        import subprocess

        self.out = open(log_dir / f"{name}.out", "w+")  # noqa: SIM115 - closed in stop()
        self.err = open(log_dir / f"{name}.err", "w+")  # noqa: SIM115
        self.proc = subprocess.Popen([executable(name), *args], stdout=self.out, stderr=self.err,
                                     env=os.environ.copy())

    def stop(self, timeout: float = 20.0) -> int:
        """SIGINT, then wait; returns the exit status."""
        import signal

        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        try:
            code = self.proc.wait(timeout=timeout)
        except Exception:
            self.proc.kill()
            raise
        finally:
            self.out.close()
            self.err.close()
        return code

    def stderr(self) -> str:
        """What the node logged (rcutils logs to stderr)."""
        if not self.err.closed:
            self.err.flush()
        return Path(self.err.name).read_text()


def spin_until(node, predicate, timeout: float) -> bool:  # noqa: ANN001
    """Spin the test node until predicate() holds or the timeout (s) passes."""
    import time

    import rclpy

    end = time.monotonic() + timeout
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.02)
        if predicate():
            return True
    return predicate()
