"""The package's one way to compile a function with numba, typed so a strict checker sees the function.

``numba.njit`` is untyped: a decorated function becomes a ``Dispatcher`` and every call of it an
``Any`` to mypy. ``compiled`` returns the same decorator with the function's own signature, so
the plain source and its compiled form type-check alike (pvlib's spa.py pattern: one source,
run as numpy or compiled).

``refcounts=False`` compiles without numba's reference counting (its ``_nrt=False`` flag), for
kernels that allocate nothing and only index the arrays they are given. Numba counts a reference
for every array a compiled function receives or views (``params[j]``, ``we[r]``), each an atomic
operation on the array's shared count; in the flight's per-jumper, per-sample loops those were
60 % of the compiled time (perf, issue 17). Without counts such a kernel cannot allocate: numba
refuses to compile one that does, so the flag cannot leak or free memory behind our back.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal, ParamSpec, TypeVar, cast

import numba
import numpy as np
from numba.core import event

from para_sim_ros.physics import kernel_cache


def preload_blas_check() -> bool:
    """Load scipy's ``cython_blas`` extension on its own, before numba's CPU target asks for it; True if loaded.

    When the first kernel is loaded numba imports its array functions (numba/np/arraymath.py),
    which check that a BLAS exists by importing ``scipy.linalg.cython_blas``; Python then runs
    ``scipy/linalg/__init__.py`` first, which imports every one of scipy.linalg's modules:
    0.26 s, a tenth of a 1,000-jumper ``para-sim jump`` (issue 17), for a check our kernels do
    not need (none calls BLAS). The extension module itself loads in milliseconds; registered
    under its own name, numba's import finds it and scipy.linalg is imported only by code that
    uses it (a later ``import scipy.linalg`` runs as it always does). Where anything differs
    from that layout it does nothing and numba checks as before.
    """
    name = "scipy.linalg.cython_blas"
    if name in sys.modules or "scipy.linalg" in sys.modules:
        return False
    try:
        scipy = importlib.util.find_spec("scipy")
        if scipy is None or not scipy.submodule_search_locations:
            return False
        folder = Path(next(iter(scipy.submodule_search_locations))) / "linalg"
        for suffix in importlib.machinery.EXTENSION_SUFFIXES:
            spec = importlib.util.spec_from_file_location(name, folder / f"cython_blas{suffix}")
            if spec is None or spec.loader is None or not (folder / f"cython_blas{suffix}").is_file():
                continue
            module = importlib.util.module_from_spec(spec)
            sys.modules[name] = module
            try:
                spec.loader.exec_module(module)
            except Exception:
                del sys.modules[name]
                return False
            return True
    except (ImportError, OSError, ValueError):
        return False
    return False


#: What compiling every kernel costs once, empty cache, on the 2-core machine of bench/cold.json, s
#: (`make bench`: its "every kernel" row, rounded): what the first run of an install says it waits for.
COLD_COMPILE_S = 100


class FirstCompile(event.Listener):
    """Says once a process, as numba starts compiling one of the package's kernels, what the wait is and why.

    numba fires its compile event only for a kernel it does not find in the cache (one loaded
    from it fires none), so a warm install says nothing.
    """

    def __init__(self) -> None:
        self.said = False

    def on_start(self, ev: event.Event) -> None:
        """The first compile of a package kernel: one line on stderr."""
        dispatcher = ev.data.get("dispatcher") if isinstance(ev.data, dict) else None
        module = getattr(getattr(dispatcher, "py_func", None), "__module__", "") or ""
        if self.said or not module.startswith("para_sim_ros."):
            return
        self.said = True
        sys.stderr.write(f"para-sim: compiling the simulation kernels: once after an install or an update, about "
                         f"{COLD_COMPILE_S} s on 2 cores (later runs load them from the cache in under a second)\n")
        sys.stderr.flush()

    def on_end(self, ev: event.Event) -> None:
        """Nothing: the compile's end is the command's own output."""


preload_blas_check()
kernel_cache.refresh()  # before any kernel is loaded from numba's cache: every compiled module imports this one
event.register("numba:compile", FirstCompile())  # type: ignore[no-untyped-call]

P = ParamSpec("P")
R = TypeVar("R")
#: A quantity the plain equations compute: numpy runs them on arrays, numba compiles them for
#: floats (every argument of one call the same kind).
Real = TypeVar("Real", float, np.ndarray)


def compiled(*, refcounts: bool = True, errors: Literal["numpy", "python"] = "numpy",
             parallel: bool = False, inline: bool = False) -> Callable[[Callable[P, R]], Callable[P, R]]:
    """A decorator compiling a function in nopython mode, cached on disk (physics/kernel_cache.py).

    errors: numba's error_model ("numpy": a division by zero gives inf/NaN as numpy does;
    "python": it raises). refcounts=False: no reference counting (see the module docstring).
    parallel: numba.prange loops spread over the cores. inline: compiled into every compiled
    caller (numba's inline="always") instead of called: LLVM would not inline the right-hand
    side into RK4 by itself, and each of its four calls passed the 9-float state and four
    arrays (seven words each) on the stack, a quarter of a step's time (issue 17). Results are
    the same to the bit (no fast-math: the same operations in the same order).
    """
    options: dict[str, object] = {"cache": True, "error_model": errors}
    if not refcounts:
        options["_nrt"] = False
    if parallel:
        options["parallel"] = True
    if inline:
        options["inline"] = "always"

    njit: Any = numba.njit  # its stubs know no _nrt option

    def decorate(fn: Callable[P, R]) -> Callable[P, R]:
        return cast(Callable[P, R], njit(**options)(fn))

    return decorate


@compiled(inline=True)
def runtime_int(x: int) -> int:
    """X as compiled code's plain int64, for a value handed to a compiled callee.

    A literal int (``count = 0``, later incremented) is typed ``Literal[int](0)`` before the
    loop's increments unify it, and numba compiles every callee it flows into for that type too:
    a second full compile of each (seen: the stepping loop three times, 45 s of a cold start).
    """
    return np.int64(x)  # type: ignore[return-value]


@compiled(inline=True)
def runtime_bool(x: bool) -> bool:
    """X as compiled code's plain boolean (a literal True is a signature of its own, see ``runtime_int``)."""
    return np.bool_(x)  # type: ignore[return-value]


def set_threads(n: int) -> None:
    """Use at most n of numba's threads (1 up to the number it started with: NUMBA_NUM_THREADS)."""
    config: Any = numba.config  # its settings are set at import, unknown to the stubs
    numba.set_num_threads(max(1, min(n, int(config.NUMBA_NUM_THREADS))))


def entry_point(fn: Callable[..., R], args: tuple[Any, ...]) -> Callable[..., R]:
    """The machine code of compiled fn for these arguments' types (compiled now if it is not yet).

    Calling it skips numba's dispatcher, which types every argument again at each call: worth
    it where one signature is called very often with a large state (the pair ledger's samples).
    """
    dispatcher: Any = fn
    dispatcher(*args)
    return cast(Callable[..., R], dispatcher.overloads[tuple(dispatcher.typeof_pyval(a) for a in args)].entry_point)


def float_tuple(n: int) -> Any:
    """Numba's type of a tuple of n float64 (for typed containers' values)."""
    unituple: Any = numba.types.UniTuple
    return unituple(numba.types.float64, n)
