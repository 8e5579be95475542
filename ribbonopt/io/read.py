"""Reading user files with errors the CLI can show as one line.

Every file a user names is opened here, once: only a regular file is read (a FIFO would
block the open or the read forever, ``/dev/zero`` never ends, a device or socket is not a
file), and never more than a cap. The size is checked on the open file before a byte is
read and again while reading, so a file that grows is stopped at the cap too.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from ribbonopt.errors import ProblemError

__all__ = ["read_user_text", "read_user_bytes", "check_user_file", "parse_user_json", "MAX_DOCUMENT_BYTES", "MAX_RECORD_BYTES"]

#: The largest problem, tuning, muscle-data or other text document read: a problem with
#: the 100 000 scenarios the loader allows is about 10 MB.
MAX_DOCUMENT_BYTES = 64 << 20
#: The largest measurement record read (512 MiB): an hour at 1 kHz of eight channels as text
#: (3.6 × 10⁶ rows, about 360 MB), or 2.3 hours of them as TDMS. Reading text takes up to
#: seven times the file's size in memory, so a longer recording is split into files.
MAX_RECORD_BYTES = 512 << 20

#: Non-blocking, so opening a FIFO with no writer returns at once (POSIX); binary on Windows.
_OPEN_FLAGS = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_BINARY", 0)
_KINDS = ((stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))


def _size(n: int) -> str:
    return f"{n / (1 << 30):.3g} GiB" if n >= 1 << 30 else f"{n / (1 << 20):.3g} MiB"


def _open_regular(path: str | Path, what: str, max_bytes: int) -> tuple[int, int]:
    """(descriptor, size) of a regular file; ProblemError for anything else. Opened
    non-blocking, so a FIFO with no writer does not hang the open."""
    src = str(path)
    try:
        fd = os.open(src, _OPEN_FLAGS)
    except FileNotFoundError:
        raise ProblemError(f"{what} not found", file=src) from None
    except IsADirectoryError:
        raise ProblemError(f"is a folder, not a {what}", file=src) from None
    except PermissionError:
        raise ProblemError(f"cannot read the {what}: permission denied", file=src) from None
    except OSError as exc:
        try:  # a socket cannot be opened (ENXIO): say what it is
            if stat.S_ISSOCK(os.stat(src).st_mode):
                raise ProblemError(f"is a socket, not a file: a {what} is read from a regular file only",
                                   file=src) from None
        except OSError:
            pass
        raise ProblemError(f"cannot read the {what}: {exc.strerror or exc}", file=src) from None
    st = os.fstat(fd)
    why = None
    if stat.S_ISDIR(st.st_mode):
        why = f"is a folder, not a {what}"
    elif not stat.S_ISREG(st.st_mode):
        kind = next((k for test, k in _KINDS if test(st.st_mode)), "something other than a regular file")
        why = f"is {kind}, not a file: a {what} is read from a regular file only"
    elif st.st_size > max_bytes:
        why = f"is {_size(st.st_size)}, above the {_size(max_bytes)} a {what} may have"
    if why is not None:
        os.close(fd)
        raise ProblemError(why, file=src)
    return fd, st.st_size


def check_user_file(path: str | Path, what: str, *, max_bytes: int = MAX_DOCUMENT_BYTES) -> None:
    """Refuse, as :func:`read_user_bytes` would, what is not a regular file of at most
    ``max_bytes``, without reading it (for a file that is hashed or read later)."""
    os.close(_open_regular(path, what, max_bytes)[0])


def read_user_bytes(path: str | Path, what: str, *, max_bytes: int = MAX_DOCUMENT_BYTES) -> bytes:
    """The bytes of a user's regular file of at most ``max_bytes``; ProblemError naming it
    otherwise (missing, a folder, a FIFO or device, too large, unreadable)."""
    fd, size = _open_regular(path, what, max_bytes)
    try:
        with os.fdopen(fd, "rb", buffering=0) as fh:
            data = fh.read(size)  # one allocation of the size fstat gave
            more = []
            total = len(data)
            while chunk := fh.read(1 << 20):  # the file grew since: read on, to the cap
                total += len(chunk)
                if total > max_bytes:
                    raise ProblemError(f"grew above the {_size(max_bytes)} a {what} may have while it was read",
                                       file=str(path))
                more.append(chunk)
    except OSError as exc:
        raise ProblemError(f"cannot read the {what}: {exc.strerror or exc}", file=str(path)) from None
    return data + b"".join(more) if more else data


def read_user_text(path: str | Path, what: str) -> str:
    """Text of a user's file; ProblemError naming it when it is missing, not a regular file,
    too large, unreadable or not UTF-8."""
    raw = read_user_bytes(path, what)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ProblemError(f"cannot read {what}: {exc}", file=str(path)) from None
    if "\x00" in text:
        raise ProblemError(f"a binary file, not a {what} (text)", file=str(path))
    return text


def parse_user_json(raw: bytes, path: str | Path, what: str):
    """The JSON value of a user's file; ProblemError for anything that is not JSON text,
    including nesting too deep for the parser (a file of 100 000 brackets)."""
    import json

    from ribbonopt.io.names import printable

    try:
        return json.loads(raw.decode("utf-8-sig"))
    except UnicodeDecodeError:
        raise ProblemError(f"not a {what}: not UTF-8 text", file=str(path)) from None
    except json.JSONDecodeError as exc:
        raise ProblemError(f"not valid JSON: {printable(exc, 160)}", file=str(path)) from None
    except RecursionError:
        raise ProblemError("not a usable JSON file: nested too deeply", file=str(path)) from None
