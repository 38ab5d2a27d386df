"""physics/jit.py: kernels without reference counts cannot allocate; the typed helpers do what numba does."""

import numba
import numpy as np
import pytest
from numba.core.errors import TypingError

from para_sim_ros.physics.jit import compiled, entry_point, float_tuple, set_threads


@compiled(refcounts=False)
def _row_sums(a: np.ndarray, out: np.ndarray) -> None:
    for j in range(a.shape[0]):
        row = a[j]  # a view: free without reference counts
        out[j] = row[0] + row[1] + row[2]


@compiled(refcounts=False)
def _allocates(n: int) -> float:
    return float(np.empty(n).sum())


@compiled()
def _counted_sum(a: np.ndarray) -> float:
    return float(np.sum(a * 2.0))


def test_a_kernel_without_reference_counts_reads_views_and_writes_its_output():
    a = np.arange(30.0).reshape(10, 3)
    out = np.empty(10)
    _row_sums(a, out)
    assert np.array_equal(out, a.sum(axis=1))


def test_a_kernel_without_reference_counts_that_allocates_is_refused_at_compile_time():
    with pytest.raises(TypingError):
        _allocates(3)


def test_the_entry_point_gives_the_dispatchers_result():
    a = np.linspace(0.0, 1.0, 7)
    fast = entry_point(_counted_sum, (a,))
    assert fast(a) == _counted_sum(a) == pytest.approx(7.0)


def test_set_threads_clamps_to_one_and_to_the_number_numba_started_with():
    most = numba.config.NUMBA_NUM_THREADS
    before = numba.get_num_threads()
    try:
        set_threads(0)
        assert numba.get_num_threads() == 1
        set_threads(most + 100)
        assert numba.get_num_threads() == most
    finally:
        numba.set_num_threads(before)


def test_float_tuple_is_numbas_tuple_of_floats():
    assert float_tuple(3) == numba.types.UniTuple(numba.types.float64, 3)


def test_numbas_blas_check_finds_the_preloaded_extension_and_scipy_linalg_still_imports_whole(tmp_path):
    """A fresh process: a kernel loads without scipy.linalg's 40 modules; np.dot compiles (BLAS found); later
    ``import scipy.linalg`` works as always."""
    import subprocess
    import sys

    code = """
import sys
import numba
import numpy as np
from para_sim_ros.physics import jit
assert 'scipy.linalg.cython_blas' in sys.modules, 'not preloaded'
@numba.njit
def dot(a, b):
    return np.dot(a, b)
print(dot(np.arange(3.0), np.arange(3.0)), 'scipy.linalg' in sys.modules)
import scipy.linalg
print(float(scipy.linalg.solve(np.diag([2.0, 4.0]), np.array([2.0, 8.0]))[1]))
assert not jit.preload_blas_check()  # once is enough: never twice
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                         cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split() == ["5.0", "False", "2.0"]


def test_the_kernel_cache_hashes_every_module_that_compiles_a_kernel():
    """numba keys a cached kernel to its own file only: every module whose functions a kernel compiles (a
    ``compiled(...)`` decorator, or a function handed to one) must be among kernel_cache.sources(), or an edit
    to it loads stale machine code (a hand-kept list forgot cluster/sleepers.py: found in session 13).

    The compiled functions are found here by importing every module of the package and asking each numba
    dispatcher where its Python function lives; kernel_cache finds its sources by reading the code."""
    import importlib
    import pkgutil
    from pathlib import Path

    from numba.core.registry import CPUDispatcher

    import para_sim_ros
    from para_sim_ros.physics import kernel_cache

    package = Path(para_sim_ros.__file__).resolve().parent
    hashed = {p.resolve() for p in kernel_cache.sources(package)}
    homes: dict[Path, list[str]] = {}
    for info in pkgutil.walk_packages(para_sim_ros.__path__, "para_sim_ros."):
        if info.name.endswith("__main__"):
            continue
        module = importlib.import_module(info.name)
        for obj in vars(module).values():
            if isinstance(obj, CPUDispatcher):
                home = Path(obj.py_func.__code__.co_filename).resolve()
                homes.setdefault(home, []).append(obj.py_func.__qualname__)
    assert len(homes) >= 12  # the search finds the kernels' modules
    missing = {str(p.relative_to(package)): names for p, names in homes.items() if p not in hashed}
    assert missing == {}
    # and what they import: a constant read by a kernel is frozen into its machine code
    assert {package / "physics" / "atmosphere.py", package / "physics" / "engine.py"} <= hashed


def test_a_cold_start_says_once_that_it_compiles_and_a_warm_one_says_nothing(tmp_path):
    """The first compile of a package kernel in a process prints one line naming the wait; a kernel loaded
    from the cache prints none (numba fires its compile event only for what it compiles)."""
    import os
    import subprocess
    import sys

    code = """
import numpy as np
from para_sim_ros.physics import turbulence
for _ in range(2):  # the package's cheapest kernel to compile: an AR(1) recursion
    print(turbulence._ar1(np.full(4, 0.5), np.ones((2, 5))).tolist())
"""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    runs = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600, env=env,
                           cwd=tmp_path) for _ in range(2)]
    for r in runs:
        assert r.returncode == 0, r.stderr[-2000:]
    cold, warm = (r.stderr.count("para-sim: compiling the simulation kernels") for r in runs)
    assert (cold, warm) == (1, 0), runs[0].stderr[-2000:]
    assert runs[0].stdout == runs[1].stdout
