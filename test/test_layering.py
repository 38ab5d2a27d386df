"""Dependency direction: physics, cluster, studies and the recording reader never import rclpy."""

import subprocess
import sys

from conftest import ROOT

MODULES = ["para_sim_ros.physics.engine", "para_sim_ros.physics.run", "para_sim_ros.cluster.pairs",
           "para_sim_ros.cluster.planner", "para_sim_ros.studies.reproduce", "para_sim_ros.recording.reader",
           "para_sim_ros.recording.writer", "para_sim_ros.analysis.report", "para_sim_ros.cli"]


def test_offline_modules_import_no_ros():
    code = "import importlib, sys\n" + "".join(f"importlib.import_module({m!r})\n" for m in MODULES) + (
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in {'rclpy', 'rosgraph_msgs'})\n"
        "assert not bad, bad\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr


# -- the import graph, read from the source -------------------------------------------------------
import ast  # noqa: E402
from pathlib import Path  # noqa: E402

PACKAGE = ROOT / "para_sim_ros"
#: What each layer may import (besides itself). physics is the bottom: the equations need
#: nothing but the shared exceptions; the nodes never reach up into the command line.
ALLOWED = {
    "errors": set(), "resources": set(), "progress": set(),
    "physics": {"errors"},
    "fileio": {"errors"},
    "recording": {"errors", "fileio"},
    "plots": {"errors", "fileio", "physics"},
    "cluster": {"errors", "fileio", "physics", "plots", "progress"},
    "analysis": {"errors", "fileio", "physics", "plots", "cluster", "recording"},
    "mapping": {"errors", "physics", "cluster"},  # a CARP on a map (GeoJSON, KML)
    "studies": {"errors", "fileio", "physics", "plots", "cluster", "resources", "progress"},
    "ros": {"errors", "fileio", "physics", "cluster", "recording", "analysis"},
    "cli": {"errors", "fileio", "physics", "plots", "cluster", "recording", "analysis", "studies", "ros", "progress",
            "resources", "mapping"},
    "__main__": {"cli"},
}


def _modules() -> dict[str, Path]:
    out = {}
    for f in PACKAGE.rglob("*.py"):
        name = ".".join(f.relative_to(ROOT).with_suffix("").parts)
        out[name.removesuffix(".__init__")] = f
    return out


def _graph() -> tuple[dict[str, set[str]], list[str]]:
    """Each module's imports of the package's modules (any depth, lazy ones too), and private-name uses."""
    mods = _modules()
    edges, private = {}, []
    for name, f in mods.items():
        pkg = name if f.name == "__init__.py" else name.rsplit(".", 1)[0]
        tree = ast.parse(f.read_text())
        deps, aliases = set(), {}
        for n in ast.walk(tree):
            if isinstance(n, ast.ImportFrom):
                parts = pkg.split(".")
                mod = ".".join(parts[:len(parts) - n.level + 1] + ([n.module] if n.module else [])) if n.level \
                    else (n.module or "")
                if not mod.startswith("para_sim_ros"):
                    continue
                for a in n.names:
                    if f"{mod}.{a.name}" in mods:
                        deps.add(f"{mod}.{a.name}")
                        aliases[a.asname or a.name] = f"{mod}.{a.name}"
                    else:
                        deps.add(mod)
                        if a.name.startswith("_"):
                            private.append(f"{name} imports {mod}.{a.name}")
            elif isinstance(n, ast.Import):
                for a in n.names:
                    if a.name in mods:
                        deps.add(a.name)
                        if a.asname:
                            aliases[a.asname] = a.name
        for n in ast.walk(tree):  # module._name
            if isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name) and n.value.id in aliases \
                    and n.attr.startswith("_") and not n.attr.startswith("__"):
                private.append(f"{name} uses {aliases[n.value.id]}.{n.attr}")
        deps.discard(name)
        edges[name] = {d for d in deps if d in mods}
    return edges, private


def _layer(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


def test_no_import_cycle():
    edges, _ = _graph()
    state: dict[str, int] = {}
    path: list[str] = []

    def visit(m: str) -> None:
        state[m] = 1
        path.append(m)
        for d in sorted(edges[m]):
            if state.get(d) == 1:
                raise AssertionError("import cycle: " + " -> ".join(path[path.index(d):] + [d]))
            if d not in state:
                visit(d)
        path.pop()
        state[m] = 2

    for m in sorted(edges):
        if m not in state:
            visit(m)
    assert len(edges) > 50  # the whole package was read


def test_no_module_reaches_for_another_modules_private_names():
    _, private = _graph()
    assert not private, private


def test_each_layer_imports_only_the_layers_below_it():
    edges, _ = _graph()
    wrong = sorted(f"{a} imports {b}" for a, ds in edges.items() for b in ds
                   if _layer(a) != _layer(b) and _layer(b) not in ALLOWED[_layer(a)])
    assert not wrong, wrong
    assert {_layer(m) for m in edges} <= set(ALLOWED) | {"para_sim_ros"}
