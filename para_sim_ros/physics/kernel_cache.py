"""Keep numba's on-disk kernel cache in step with the kernel's source.

numba keys each cached function to its own file's timestamp only, so a kernel in stepping.py
that inlines equations from dynamics.py or canopy.py would load stale machine code after
those files change (seen: a new inflation law ignored until the cache was removed). The
cache is dropped whenever the hash of the kernel's source files changes.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

#: The files whose code the compiled kernels contain.
SOURCES = ("jit.py", "atmosphere.py", "canopy.py", "deployment.py", "inflation.py", "dynamics.py", "engine.py",
           "stepping.py", "turbulence.py", "viewing.py", "interpolation.py", "../cluster/geometry.py",
           "../cluster/clearance.py", "../cluster/neighbours.py", "../cluster/ledger_kernel.py",
           "../cluster/sleep_sweep.py", "../cluster/sleepers.py", "../cluster/flight.py")
#: The folders whose numba caches hold such kernels (the pair ledger's flight inlines the engine's).
CACHES = (".", "../cluster")


def refresh(here: Path | None = None) -> bool:
    """Remove the cached kernels if the sources changed since they were compiled; True if removed."""
    here = here or Path(__file__).resolve().parent
    digest = hashlib.sha256(b"".join((here / name).read_bytes() for name in SOURCES)).hexdigest()
    stamp = here / "__pycache__" / "kernel-source.sha256"
    try:
        if stamp.is_file() and stamp.read_text() == digest:
            return False
        removed = False
        for folder in CACHES:
            cache = here / folder / "__pycache__"
            for f in [*cache.glob("*.nbi"), *cache.glob("*.nbc")]:
                f.unlink(missing_ok=True)
                removed = True
        stamp.parent.mkdir(exist_ok=True)
        stamp.write_text(digest)
        return removed
    except OSError:  # a read-only install: numba then does not cache there either
        return False
