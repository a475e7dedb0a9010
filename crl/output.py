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
import errno
import os
import stat
import sys
from collections.abc import Iterator
from pathlib import Path

from crl.errors import UsageError

TYPE_CHECKING = False  # typing.TYPE_CHECKING; typing and tempfile cost a run that writes nothing ~15 ms
if TYPE_CHECKING:
    from typing import IO

STDOUT = "<stdout>"


def _cannot(name: str, err: OSError) -> UsageError:
    return UsageError(f"cannot write {name}: {err.strerror or err}")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


class _Sink:
    """A stream over a binary one that writes all it is given or raises. Python's buffered writer reports a
    short write (a file-size limit reached: the rest is refused) only in its return value, which its text
    streams ignore, so the rest would be lost without an error."""

    def __init__(self, binary: IO[bytes], encoding: str = "utf-8", errors: str = "strict"):
        self.binary, self.encoding, self.errors = binary, encoding, errors

    def write(self, data: str | bytes) -> int:
        view = memoryview(data.encode(self.encoding, self.errors) if isinstance(data, str) else data)
        while view:
            written = self.binary.write(view)
            if not written:
                raise OSError(errno.EIO, "the write made no progress")
            view = view[written:]
        return len(data)

    def writelines(self, lines) -> None:
        for line in lines:
            self.write(line)

    def flush(self) -> None:
        self.binary.flush()


@contextlib.contextmanager
def writing(path: str | os.PathLike | None) -> Iterator[_Sink]:
    """A stream to `path` (None: standard output) that takes text (as UTF-8; stdout: in its encoding) or bytes,
    committed when the block ends without an error.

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
        with _stdout() as stream:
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
            with open(target, "wb") as stream:
                yield _Sink(stream)
        except OSError as err:
            raise _cannot(name, err) from None
        return
    import tempfile

    try:
        fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    except OSError as err:
        raise _cannot(name, err) from None
    try:
        with os.fdopen(fd, "wb") as stream:
            yield _Sink(stream)
        os.chmod(tmp, stat.S_IMODE(mode) if mode is not None else 0o666 & ~_umask())
        os.replace(tmp, target)
    except OSError as err:
        raise _cannot(name, err) from None
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)


@contextlib.contextmanager
def _stdout() -> Iterator[_Sink]:
    stream = sys.stdout
    try:
        stream.flush()  # what print() left in the text layer comes first
        sink = _Sink(stream.buffer, stream.encoding, stream.errors or "strict") if hasattr(stream, "buffer") \
            else stream  # a stream without bytes underneath (a test's capture) takes text as it is
        yield sink
        sink.flush()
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
    with writing(path) as stream:
        stream.write(data)
