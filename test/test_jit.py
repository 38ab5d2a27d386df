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
    """numba keys a cached kernel to its own file only: a module whose functions a kernel compiles in (a
    ``compiled(...)`` decorator, or a function handed to one) must be in kernel_cache.SOURCES, or an edit to
    it loads stale machine code (cluster/sleepers.py was missing: found in session 13)."""
    import re
    from pathlib import Path

    from para_sim_ros.physics import kernel_cache

    here = Path(kernel_cache.__file__).resolve().parent
    package = here.parent
    hashed = {(here / name).resolve() for name in kernel_cache.SOURCES}
    assert all(p.is_file() for p in hashed)
    compiles = {p.resolve() for p in package.rglob("*.py")
                if re.search(r"\bcompiled\(", p.read_text()) and p.name != "kernel_cache.py"}
    assert compiles - hashed == set(), sorted(str(p.relative_to(package)) for p in compiles - hashed)
    assert len(compiles) >= 10  # the search finds the kernels' modules (jit.py itself among them)
