"""Keep numba's on-disk kernel cache in step with the kernel's source.

numba keys each cached function to its own file's timestamp only, so a kernel in stepping.py
that inlines equations from dynamics.py or canopy.py would load stale machine code after
those files change (seen: a new inflation law ignored until the cache was removed; a
hand-kept list of the files once forgot cluster/sleepers.py). The cache is dropped whenever
the hash of the kernel's source files (``sources``, found by reading the package) changes.
"""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

#: A module compiles a kernel if it calls the package's decorator (physics/jit.py).
_COMPILES = re.compile(r"\bcompiled\(")
#: ``from para_sim_ros.X import a, b`` (parenthesised lists, indented and commented lines included): module
#: X, and X.a where that is a module; and ``import para_sim_ros.X``.
_IMPORT = re.compile(r"^[ \t]*from para_sim_ros\.([\w.]+) import (?:\(([^)]*)\)|([\w, ]+))", re.MULTILINE)
_PLAIN = re.compile(r"^[ \t]*import para_sim_ros\.([\w.]+)", re.MULTILINE)


def sources(package: Path | None = None) -> list[Path]:
    """Every module whose code or constants a compiled kernel may hold, found from the source itself.

    The modules that compile a kernel (a ``compiled(...)`` call) and, transitively, the package's
    modules they import: numba compiles a called function's code into its caller and freezes the
    globals it reads (constants of another module included), so any of these may be in the
    machine code. A superset is safe (an edit to one recompiles once); a missing one loads stale
    code. Sorted absolute paths.
    """
    package = package or Path(__file__).resolve().parent.parent
    todo = [p for p in package.rglob("*.py") if "__pycache__" not in p.parts and _COMPILES.search(p.read_text())]
    found: set[Path] = set()
    while todo:
        here = todo.pop()
        if here in found:
            continue
        found.add(here)
        text = here.read_text()
        for module in _PLAIN.findall(text):
            base = package.joinpath(*module.split("."))
            todo += [p for p in (base.with_suffix(".py"), base / "__init__.py") if p.is_file()]
        for module, listed, names in _IMPORT.findall(text):
            base = package.joinpath(*module.split("."))
            for name in (n.split("#")[0].split(" as ")[0].strip() for n in (listed or names).split(",")):
                if (base / f"{name}.py").is_file():
                    todo.append(base / f"{name}.py")
            if base.with_suffix(".py").is_file():
                todo.append(base.with_suffix(".py"))
    return sorted(found)


def refresh(here: Path | None = None) -> bool:
    """Remove the cached kernels if the sources changed since they were compiled; True if removed."""
    here = here or Path(__file__).resolve().parent
    try:
        files = sources(here.parent)
        digest = hashlib.sha256(b"".join(f.read_bytes() for f in files)).hexdigest()
        stamp = here / "__pycache__" / "kernel-source.sha256"
        if stamp.is_file() and stamp.read_text() == digest:
            return False
        removed = False
        for folder in sorted({f.parent for f in files if _COMPILES.search(f.read_text())}):
            cache = folder / "__pycache__"
            for f in [*cache.glob("*.nbi"), *cache.glob("*.nbc")]:
                f.unlink(missing_ok=True)
                removed = True
        stamp.parent.mkdir(exist_ok=True)
        stamp.write_text(digest)
        return removed
    except OSError:  # a read-only install: numba then does not cache there either
        return False
