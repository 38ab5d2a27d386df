"""Test session setup: DDS on loopback only, a domain id of this session's own."""

from __future__ import annotations

import os
import sys
from pathlib import Path

# Before anything can import rclpy: Fast DDS must not multicast onto the network, and
# concurrent test sessions on this machine must not see each other.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
# pytest-xdist workers (make test) each take one of four domains of their session (the session
# known by the controller's pid, their parent); a plain pytest run takes one by its own pid.
_WORKER = os.environ.get("PYTEST_XDIST_WORKER", "")
if _WORKER.startswith("gw"):
    os.environ["ROS_DOMAIN_ID"] = str(100 + ((os.getppid() % 32) * 4 + int(_WORKER[2:])) % 130)
else:
    os.environ["ROS_DOMAIN_ID"] = str(100 + os.getpid() % 130)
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


# -- `make check`: the tests that need no DDS and no subprocess ---------------------------------
#: Names whose mention makes a test (or a helper or fixture it uses) start processes or DDS.
_PROCESS_NAMES = frozenset({"subprocess", "run_cli", "NodeProcess", "executable", "rclpy", "ros_context",
                            "spin_until", "run_live", "Popen", "LocalCluster", "Client", "<workers>"})


def _process_functions(path: Path, names: frozenset[str] = _PROCESS_NAMES) -> set[str]:
    """Top-level functions of a test module that start processes or DDS, directly or through each other.

    A fixed point over the module's functions: one that names a _PROCESS_NAMES entry, or a
    function already found, is one too (helpers and fixtures alike).
    """
    import ast

    def used(node: ast.AST) -> set[str]:
        """The names a function mentions; "<workers>" for a call with workers= other than 0 (Dask processes)."""
        out = {n.id if isinstance(n, ast.Name) else n.attr for n in ast.walk(node)
               if isinstance(n, (ast.Name, ast.Attribute))}
        if any(isinstance(n, ast.keyword) and n.arg == "workers"
               and not (isinstance(n.value, ast.Constant) and n.value.value == 0) for n in ast.walk(node)):
            out.add("<workers>")
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            out |= {a.arg for a in node.args.args}  # the fixtures it takes
        return out

    tree = ast.parse(path.read_text())
    bodies = {node.name: used(node) for node in tree.body if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))}
    for node in tree.body:  # methods of test classes count as their class's
        if isinstance(node, ast.ClassDef):
            for item in node.body:
                if isinstance(item, ast.FunctionDef):
                    bodies[f"{node.name}.{item.name}"] = used(item)
    found: set[str] = set()
    while True:
        more = {name for name, used in bodies.items()
                if name not in found and used & (names | found)}
        if not more:
            return found
        found |= more


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "process: starts a subprocess or uses DDS (left out by `make check`)")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Mark every test that starts a subprocess or DDS `process`, found from its module's source."""
    here = Path(__file__).resolve().parent
    # helpers shared by the test modules (this file's, hostile.py's, safety.py's) that start processes count too
    names = _PROCESS_NAMES | {n for f in ("conftest.py", "hostile.py", "safety.py") for n in _process_functions(here / f)}
    cache: dict[Path, set[str]] = {}
    for item in items:
        path = Path(str(item.fspath))
        if path not in cache:
            cache[path] = _process_functions(path, names)
        found = cache[path]
        name = item.originalname if isinstance(item, pytest.Function) else item.name
        cls = item.cls.__name__ + "." if getattr(item, "cls", None) is not None else ""
        if f"{cls}{name}" in found or name in found or found & set(getattr(item, "fixturenames", ())) \
                or "ros_context" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.process)


@pytest.fixture(autouse=True)
def _unmarked_tests_start_nothing(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> None:
    """A test not marked `process` that starts Python, a node, a worker process or DDS fails (`make check` holds).

    Other programs a library runs on its own (matplotlib's fc-list for a cold font cache) pass.
    """
    if request.node.get_closest_marker("process") is not None:
        return
    import multiprocessing.process
    import subprocess

    import rclpy

    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError(f"{request.node.nodeid} starts a process or DDS but is not marked `process`: "
                             "name what starts it in conftest._PROCESS_NAMES")

    popen = subprocess.Popen.__init__

    def guarded(self: subprocess.Popen, argv: object, *args: object, **kwargs: object) -> None:
        first = argv[0] if isinstance(argv, (list, tuple)) and argv else argv
        program = Path(str(first))
        if program == Path(sys.executable) or program.parent == BIN or program.name.startswith("python"):
            refuse()
        popen(self, argv, *args, **kwargs)

    monkeypatch.setattr(subprocess.Popen, "__init__", guarded)
    monkeypatch.setattr(multiprocessing.process.BaseProcess, "start", refuse)
    monkeypatch.setattr(rclpy, "init", refuse)
