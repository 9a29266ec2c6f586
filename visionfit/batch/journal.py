"""``results.jsonl``: one JSON line per image, appended whole, repaired after a crash.

Each line is written by a single ``write`` on a file opened for appending and
flushed at once, so a finished image is on disk (in the page cache) whatever
happens to the process next. A process killed in the middle of a write can
leave at most one torn line at the end; :class:`Journal` cuts it off when it
opens the file. When a write fails (a full disk) the file is cut back to its
last whole line and a :class:`~visionfit.VisionfitError` says why. The last line
of an image is its result; :meth:`Journal.compact` rewrites the file (whole or
not at all) with only those.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, field

from ..errors import VisionfitError
from ..io.files import describe_os_error, write_text

RESULTS_NAME = "results.jsonl"


def params_hash(params: dict) -> str:
    """A short hash of the detection parameters (and anything else that shapes a line).

    Examples
    --------
    >>> params_hash({"sigma": 1.0, "fitter": "auto"}) == params_hash({"fitter": "auto", "sigma": 1.0})
    True
    """
    text = json.dumps(params, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def file_fingerprint(path: str, content_hash: bool = False) -> dict | None:
    """Size and modification time of a file (and its SHA-256 with ``content_hash``); None if it cannot be read."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    fingerprint = {"size": st.st_size, "mtime_ns": st.st_mtime_ns}
    if content_hash:
        try:
            fingerprint["sha256"] = _sha256(path)
        except OSError:
            return None
    return fingerprint


def _sha256(path: str) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def same_file(old: dict | None, new: dict | None, content_hash: bool) -> bool:
    """Whether two fingerprints name the same content (by hash with ``content_hash``, else size and time)."""
    if old is None or new is None:
        return old is None and new is None
    if content_hash:
        return old.get("sha256") is not None and old.get("sha256") == new.get("sha256")
    return old.get("size") == new.get("size") and old.get("mtime_ns") == new.get("mtime_ns")


@dataclass
class Journal:
    """An open ``results.jsonl``: the records read from it, and appends to it.

    Attributes
    ----------
    path : str
        The file.
    records : dict
        The last record of each image, by its ``"image"`` path.
    lines : int
        How many whole lines the file holds.
    repaired : int
        Bytes of a torn or unreadable tail cut off on opening (0 for none).
    """

    path: str
    records: dict = field(default_factory=dict)
    lines: int = 0
    repaired: int = 0
    _fd: int | None = None

    @classmethod
    def open(cls, folder: str) -> Journal:
        """Open (or create) ``folder/results.jsonl``, cutting off a torn last line."""
        journal = cls(os.path.join(folder, RESULTS_NAME))
        try:
            os.makedirs(folder, exist_ok=True)
            journal._load()
            journal._fd = os.open(journal.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
        except OSError as exc:
            raise VisionfitError(f"{journal.path}: cannot open the results ({describe_os_error(exc)})") from None
        return journal

    def _load(self) -> None:
        try:
            with open(self.path, "rb") as fh:
                data = fh.read()
        except FileNotFoundError:
            return
        lines, good = data.splitlines(keepends=True), 0
        for number, line in enumerate(lines, 1):
            record = _parse(line)
            if record is None and number < len(lines):
                raise VisionfitError(f"{self.path}: line {number} is not a visionfit result; "
                                     "use another output folder or remove the line")
            if record is None:
                self.repaired = len(line)
                os.truncate(self.path, good)
                return
            self.records[record["image"]] = record
            self.lines += 1
            good += len(line)

    def append(self, record: dict) -> None:
        """Write one record as one line and flush it; on failure leave no partial line."""
        data = (json.dumps(record, allow_nan=False) + "\n").encode("utf-8")
        start = os.lseek(self._fd, 0, os.SEEK_END)
        try:
            written = os.write(self._fd, data)
            while written < len(data):
                written += os.write(self._fd, data[written:])
        except OSError as exc:
            self._cut_back(start)
            raise VisionfitError(f"{self.path}: cannot write the result of {record['image']} "
                                 f"({describe_os_error(exc)}); rerun the same command to resume") from None
        self.records[record["image"]] = record
        self.lines += 1

    def _cut_back(self, size: int) -> None:
        try:
            os.ftruncate(self._fd, size)
        except OSError:
            pass

    def compact(self) -> None:
        """Rewrite the file with only the last line of each image, if it holds others."""
        if self.lines == len(self.records):
            return
        text = "".join(json.dumps(r, allow_nan=False) + "\n" for r in self.records.values())
        try:
            write_text(self.path, text)
            self._reopen()
        except OSError as exc:
            raise VisionfitError(f"{self.path}: cannot rewrite the results ({describe_os_error(exc)}); "
                                 "they are complete as they are") from None
        self.lines = len(self.records)

    def _reopen(self) -> None:
        os.close(self._fd)
        self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)

    def close(self) -> None:
        """Flush to the disk and close."""
        if self._fd is None:
            return
        try:
            os.fsync(self._fd)
        except OSError:
            pass
        os.close(self._fd)
        self._fd = None


def _parse(line: bytes) -> dict | None:
    """A whole line's record, or None for a torn or foreign line."""
    if not line.endswith(b"\n"):
        return None
    try:
        record = json.loads(line)
    except ValueError:
        return None
    return record if isinstance(record, dict) and isinstance(record.get("image"), str) else None
