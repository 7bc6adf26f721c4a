"""The one guard for reading a file: a regular file, its size bounded before a byte is read, named in every error.

Every input file a user names (a definition, a ``--map`` or ``sensors.mapping``
file, a tread or fleet table, a field log, a file given to ``feedmix calibrate``)
and every record read back from a run folder goes through :func:`check_file`
or :func:`read_bytes`.  A named pipe (FIFO), a device such as ``/dev/zero``,
a socket, a folder or a file above the reader's limit is a one-line
:class:`~feedmix.errors.InputFileError` before anything is read, so no input
can hang a command or exhaust its memory.  The file is opened without
blocking (a FIFO with no writer opens at once) and checked on the open
descriptor, so what is read is what was checked.
"""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path

from .errors import InputFileError

#: Largest TOML or JSON file read [bytes] (a definition, a mapping, a run folder's record).
MAX_TEXT_BYTES = 64 << 20

_KINDS = ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a named pipe (FIFO)"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))


#: Deepest nesting of tables and arrays accepted in a TOML or JSON document (feedmix's own go 4 deep).
MAX_NESTING = 32


def nesting_depth(doc, stop: int = MAX_NESTING + 1) -> int:
    """How deeply ``doc``'s dicts and lists nest (a scalar: 0), counted without recursion, up to ``stop``."""
    depth, level = 0, [doc]
    while depth < stop:
        level = [x for x in level if isinstance(x, (dict, list))]
        if not level:
            break
        depth += 1
        level = [v for x in level for v in (x.values() if isinstance(x, dict) else x)]
    return depth


def human_bytes(n: int) -> str:
    """``n`` bytes as a short string with a binary prefix, e.g. ``'1.5 GiB'``."""
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.3g} {unit}" if unit != "B" else f"{n} B"
        n /= 1024
    return f"{n:.3g} GiB"  # pragma: no cover


def _open(path: Path, follow_links: bool) -> int:
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0)
    if not follow_links:
        flags |= getattr(os, "O_NOFOLLOW", 0)
    try:
        return os.open(path, flags)
    except FileNotFoundError:
        raise InputFileError(path, "file not found") from None
    except IsADirectoryError:
        raise InputFileError(path, "is a folder, not a file") from None
    except OSError as exc:
        if exc.errno == errno.ELOOP and not follow_links:
            raise InputFileError(path, "is a symbolic link; feedmix does not follow links in a run folder") from None
        raise InputFileError(path, f"cannot be read: {exc.strerror or exc}") from None


def _checked(path: Path, fd: int, max_bytes: int, hint: str) -> int:
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode):
        kind = next((name for test, name in _KINDS if test(st.st_mode)), "not a regular file")
        raise InputFileError(path, f"is {kind}, not a regular file; give a file")
    if st.st_size > max_bytes:
        raise InputFileError(path, f"file is {human_bytes(st.st_size)}, above the {human_bytes(max_bytes)} limit"
                                   + (f" {hint}" if hint else ""))
    return st.st_size


def check_file(path, max_bytes: int, hint: str = "", follow_links: bool = True) -> int:
    """The size [bytes] of ``path`` once it is known to be a regular file of at most ``max_bytes``.

    For readers that open the file themselves (a streamed log); ``hint`` ends the
    too-large message (how to raise the limit).  Raises :class:`InputFileError`.
    """
    path = Path(path)
    fd = _open(path, follow_links)
    try:
        return _checked(path, fd, max_bytes, hint)
    finally:
        os.close(fd)


def read_bytes(path, max_bytes: int, limit: int | None = None, hint: str = "", follow_links: bool = True) -> bytes:
    """The bytes of ``path`` (at most ``limit`` of them), after :func:`check_file`'s checks on the open file.

    A file that grows past ``max_bytes`` while it is read is refused as well.
    """
    path = Path(path)
    fd = _open(path, follow_links)
    try:
        _checked(path, fd, max_bytes, hint)
        want = max_bytes + 1 if limit is None else min(limit, max_bytes + 1)
        chunks, got = [], 0
        while got < want:
            block = os.read(fd, min(want - got, 1 << 24))
            if not block:
                break
            chunks.append(block)
            got += len(block)
    except OSError as exc:
        raise InputFileError(path, f"cannot be read: {exc.strerror or exc}") from None
    finally:
        os.close(fd)
    data = b"".join(chunks)
    if limit is None and len(data) > max_bytes:
        raise InputFileError(path, f"file grew above the {human_bytes(max_bytes)} limit while it was read")
    return data


def read_text(path, max_bytes: int = MAX_TEXT_BYTES, encoding: str = "utf-8", hint: str = "",
              follow_links: bool = True) -> str:
    """The text of ``path`` (:func:`read_bytes`); a file that is not ``encoding`` text is an :class:`InputFileError`."""
    raw = read_bytes(path, max_bytes, hint=hint, follow_links=follow_links)
    try:
        return raw.decode(encoding)
    except UnicodeDecodeError as exc:
        label = "UTF-8" if encoding.lower().startswith("utf-8") else encoding
        raise InputFileError(path, f"not {label} text (byte {exc.start}: {raw[exc.start:exc.start + 1]!r})") from None
