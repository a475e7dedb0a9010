"""Writing what crl produces, to standard output or to a file; every failure one clear error.

Owns: `writing` (a stream to a file or to stdout) and `write` (a whole text or bytes), used for every
output the CLI makes and for the experiment's figures.
Does not own: what is written, nor which paths a command writes (the caller checks those).

Invariants: a write that fails, for any reason the system gives (a full disk, a directory, a read-only
place, a file-size limit), raises `UsageError` ``cannot write FILE: reason``, never a bare `OSError`.
A regular file is replaced atomically (a temporary file beside it, then a rename), so a reader sees
the old file or the whole new one; a new file gets the mode the umask allows, an existing one keeps its
mode. A symbolic link is written through to its target. Anything else that exists and is not a
directory (a device, a FIFO) is opened and written directly.
"""

from __future__ import annotations

import contextlib
import os
import stat
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO

from crl.errors import UsageError

STDOUT = "<stdout>"


def _cannot(name: str, err: OSError) -> UsageError:
    return UsageError(f"cannot write {name}: {err.strerror or err}")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def writing(path: str | os.PathLike | None, *, binary: bool = False) -> Iterator[IO]:
    """A stream to `path` (None: standard output), committed when the block ends without an error.

    >>> import os
    >>> with writing("out.txt") as out:
    ...     _ = out.write("hello\\n")
    >>> open("out.txt").read(), oct(os.stat("out.txt").st_mode & 0o777) == oct(0o666 & ~_umask())
    ('hello\\n', True)
    >>> write(".", "x")
    Traceback (most recent call last):
    crl.errors.UsageError: error[usage_error]: cannot write .: Is a directory
    """
    if path is None:
        with _stdout(binary) as stream:
            yield stream
        return
    name = os.fsdecode(path)
    if not name:
        raise UsageError("cannot write '': the file name is empty")
    target = Path(os.path.realpath(name))  # through symbolic links to the file they name
    try:
        mode = os.stat(target).st_mode
    except FileNotFoundError:
        mode = None
    except OSError as err:
        raise _cannot(name, err) from None
    if mode is not None and stat.S_ISDIR(mode):
        raise UsageError(f"cannot write {name}: Is a directory")
    if mode is not None and not stat.S_ISREG(mode):
        try:
            with open(target, "wb" if binary else "w", **({} if binary else _TEXT)) as stream:
                yield stream
        except OSError as err:
            raise _cannot(name, err) from None
        return
    try:
        fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    except OSError as err:
        raise _cannot(name, err) from None
    try:
        with os.fdopen(fd, "wb" if binary else "w", **({} if binary else _TEXT)) as stream:
            yield stream
        os.chmod(tmp, stat.S_IMODE(mode) if mode is not None else 0o666 & ~_umask())
        os.replace(tmp, target)
    except OSError as err:
        raise _cannot(name, err) from None
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)


_TEXT = {"encoding": "utf-8", "newline": "\n"}


@contextlib.contextmanager
def _stdout(binary: bool) -> Iterator[IO]:
    stream = sys.stdout.buffer if binary else sys.stdout
    try:
        yield stream
        stream.flush()
    except OSError as err:
        # What could not be written stays in the buffer, and Python would fail again flushing it at
        # exit: point the descriptor at /dev/null so that the error is reported once, here.
        with contextlib.suppress(OSError, ValueError):
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, stream.fileno())
            os.close(devnull)
        if isinstance(err, BrokenPipeError):
            raise
        raise _cannot(STDOUT, err) from None


def write(path: str | os.PathLike | None, data: str | bytes) -> None:
    """Write a whole text (or bytes) to `path`, or to standard output when `path` is None."""
    with writing(path, binary=isinstance(data, bytes)) as stream:
        stream.write(data)
