"""Atomic file writes: write to a temporary name in the same folder, then rename.

An interrupted write never leaves a truncated file under the final name: an existing file
keeps its old content, whole. The new content is flushed to the disk (``fsync``) before the
rename, and the folder after it, so a power cut cannot leave an empty file either. The file gets the
permissions of an ordinary ``open(path, "w")``: 0o666 masked by the process's umask
(``tempfile.mkstemp`` alone would leave it 0o600, unreadable to colleagues).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import IO, Callable, Iterator, Union

PathLike = Union[str, "os.PathLike[str]"]


def _umask() -> int:
    """The process's umask (read by setting and restoring it)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _fsync(path: Path) -> None:
    """Flush `path` (a file, or a folder's entries) to the disk, so that after a crash the
    final name holds either the old content or the whole new one. Folders cannot be opened
    on every platform: there it is skipped."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(path: PathLike, suffix: str = "") -> Iterator[Path]:
    """Yield a temporary path beside `path`; on success rename it to `path`, else delete it.

    `suffix` is appended to the temporary name (libraries such as numpy add extensions).
    """
    final = Path(path)
    final.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{final.name}.", suffix=".tmp" + suffix, dir=final.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        # writers may have replaced the file; set the mode on what is there now
        os.chmod(tmp_path, 0o666 & ~_umask())
        _fsync(tmp_path)
        os.replace(tmp_path, final)
        _fsync(final.parent)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
        raise


def write_text(path: PathLike, text: str) -> None:
    """Write `text` to `path` atomically (UTF-8)."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def write_with(path: PathLike, writer: Callable[[IO[bytes]], None]) -> None:
    """Write bytes produced by `writer(fileobj)` to `path` atomically."""
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        writer(f)
