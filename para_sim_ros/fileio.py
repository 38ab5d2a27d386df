"""Output files that appear whole or not at all."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

from para_sim_ros.errors import ConfigError


def check_writable_dir(path: str | Path, *, field: str) -> Path:
    """Make sure files can be written in the directory, without creating it.

    A missing directory is created by the first file written into it (``atomic_write``), so a
    command that refuses its input afterwards leaves no empty output directory behind.
    """
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise ConfigError(field, f"output directory {out} is a file")
    if out.is_dir():
        if not _takes_files(out):
            raise ConfigError(field, f"output directory {out} is not writable")
        return out
    base = out.absolute().parent
    while not base.exists():
        base = base.parent
    if not base.is_dir() or not _takes_files(base):
        raise ConfigError(field, f"output directory {out} cannot be made: {base} is not a writable directory")
    return out


def _takes_files(folder: Path) -> bool:
    """Whether a file can be created in folder: tried, not inferred from its mode bits.

    root's os.access says yes to /proc, where nothing can be created.
    """
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".probe-"):
            pass
    except OSError:
        return False
    return True


def check_writable_file(path: str | Path, *, field: str) -> Path:
    """Make sure a file can be created at path (its directory exists and is writable)."""
    out = Path(path)
    parent = out.parent if str(out.parent) else Path(".")
    if out.is_dir():
        raise ConfigError(field, f"cannot write {out}: it is a directory (give a file name)")
    if not parent.is_dir() or not _takes_files(parent):
        raise ConfigError(field, f"cannot write {out}: directory {parent} is missing or not writable")
    return out


#: The file in an output directory that a run holds locked while it writes there.
LOCK_NAME = ".para-sim.lock"


@contextlib.contextmanager
def locked_dir(out: Path, *, field: str) -> Iterator[None]:
    """Hold `out` for one run: a second run into it is refused (ConfigError naming `field`), never interleaved.

    An advisory lock (flock) on out/.para-sim.lock, released when the run ends however it ends
    (the kernel drops it with the process); the lock file itself stays, empty but for the holder's pid.
    """
    import fcntl

    out.mkdir(parents=True, exist_ok=True)
    fd = os.open(out / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip()
            raise ConfigError(field, f"{out} is in use by another para-sim run"
                                     + (f" (pid {holder})" if holder.isdigit() else "")
                                     + ": give each run its own output directory") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, str(os.getpid()).encode(), 0)
        yield
    finally:
        os.close(fd)


def _umask() -> int:
    """The process's umask (read by setting and restoring it)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_write(path: str | Path, write: Callable[[Path], None]) -> Path:
    """Call write(tmp) on a temporary file beside path, then rename it into place."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)  # the output directory appears with its first file
    fd, tmp = tempfile.mkstemp(dir=out.parent if str(out.parent) else ".", prefix=f".{out.name}.", suffix=out.suffix)
    os.close(fd)
    try:
        write(Path(tmp))
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; an output file gets the user's usual mode
        os.replace(tmp, out)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return out


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write text to path atomically."""
    def write(tmp: Path) -> None:
        tmp.write_text(text, encoding="utf-8")

    return atomic_write(path, write)
