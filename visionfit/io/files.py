"""Files written whole or not at all, and OS errors said in words.

Every file visionfit writes (images, point files, figures, reports, tables) goes
through :func:`replacing`: the content is written to a temporary file in the
same folder and renamed over the target only once it is complete, so a full
disk, an error or Ctrl-C never leaves a truncated file behind.
"""

from __future__ import annotations

import errno
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path


def describe_os_error(exc: OSError) -> str:
    """A short phrase for an OS error: what a user can act on, not the errno name."""
    code = getattr(exc, "errno", None)
    if code == errno.ENOSPC:
        return "no space left on the device (the disk is full)"
    if code == errno.EDQUOT:
        return "the disk quota is exceeded"
    if code in (errno.EACCES, errno.EPERM):
        return "permission denied"
    if code == errno.ENOENT:
        return "no such file or folder"
    if code == errno.EISDIR:
        return "it is a folder"
    if code == errno.EEXIST:          # mkdir of a folder where a file is
        return "a file of that name is in the way"
    if code == errno.ENOTDIR:
        return "a part of the path is not a folder"
    if code == errno.EROFS:
        return "the file system is read-only"
    if code == errno.ENAMETOOLONG:
        return "the file name is too long"
    return exc.strerror or str(exc)


def path_text(path) -> str:
    """``path`` (str, bytes or path-like) as a str, or an ``OSError`` (EINVAL) whose text says why
    it names no file: not a path, empty, or with a NUL character. Callers say it with
    :func:`describe_os_error`, as any other OS error.

    Examples
    --------
    >>> path_text(b"out.png")
    'out.png'
    >>> describe_os_error(_no_file_name(None))
    'expected a file name, got NoneType'
    """
    try:
        text = os.fsdecode(path)
    except TypeError:
        raise _no_file_name(path) from None
    if not text or "\0" in text:
        raise OSError(errno.EINVAL, "an empty file name" if not text else "a file name with a NUL character")
    return text


def path_to_read(path, what: str, error: type[Exception]) -> str:
    """``path`` (str, bytes or path-like) of the file to read, as a str, or ``error`` saying that
    it is no path or an empty one (``Path("")`` would be the current folder); ``what`` names the
    file with its article ("an image file").

    Examples
    --------
    >>> path_to_read(b"rim.png", "an image file", ValueError)
    'rim.png'
    >>> path_to_read("", "a point file", ValueError)
    Traceback (most recent call last):
    ...
    ValueError: no point file named: the path is empty
    """
    try:
        text = os.fsdecode(path)
    except TypeError:
        raise error(f"expected the path of {what}, got {type(path).__name__}") from None
    if not text:
        raise error(f"no {what.split(' ', 1)[1]} named: the path is empty")
    return text


def _no_file_name(path) -> OSError:
    return OSError(errno.EINVAL, f"expected a file name, got {type(path).__name__}")


@contextmanager
def replacing(path, *, make_parents: bool = False):
    """Yield a temporary path beside ``path``; on success it replaces ``path``.

    On any exception (``KeyboardInterrupt`` included) the temporary file is
    removed and ``path`` is left as it was. A symbolic link's target file is
    replaced (the link stays); a target that exists and is not a regular file
    (``/dev/null``, a named pipe) is written in place. ``make_parents`` creates missing
    parent folders first. OS errors propagate as ``OSError``: callers turn them
    into their own :class:`~visionfit.VisionfitError` with :func:`describe_os_error`.

    Examples
    --------
    >>> import os, tempfile
    >>> target = os.path.join(tempfile.mkdtemp(), "out.txt")
    >>> with replacing(target) as tmp:
    ...     with open(tmp, "w") as fh:
    ...         _ = fh.write("complete")
    >>> open(target).read()
    'complete'
    """
    target = Path(os.path.realpath(os.fspath(path)))     # a link's file is replaced, not the link
    folder = target.parent
    if make_parents:
        folder.mkdir(parents=True, exist_ok=True)
    if target.exists() and not target.is_file():      # a device or a pipe: written in place
        yield str(target)
        return
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part", dir=folder)
    os.close(fd)
    try:
        yield tmp
        if target.exists():
            os.chmod(tmp, target.stat().st_mode & 0o7777)
        else:
            os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def write_bytes(path, data: bytes, *, make_parents: bool = False) -> None:
    """Write ``data`` to ``path`` whole or not at all (see :func:`replacing`)."""
    with replacing(path, make_parents=make_parents) as tmp, open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        if os.path.isfile(tmp):           # devices and pipes have nothing to sync
            os.fsync(fh.fileno())


def write_text(path, text: str, *, make_parents: bool = False) -> None:
    """Write UTF-8 ``text`` to ``path`` whole or not at all (see :func:`replacing`)."""
    write_bytes(path, text.encode("utf-8"), make_parents=make_parents)


def _umask() -> int:
    """The process's umask, read without changing it (os.umask would, for every thread)."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    return 0o022
