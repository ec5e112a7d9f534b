"""A results file that survives a kill: Parquet parts plus a journal of records.

The results "file" is a Parquet dataset directory (``pandas.read_parquet``
reads it whole).  The rows of the runs that complete together (a chunk's)
are appended at once as one record to ``_journal.bin`` (flushed to the
operating system at once, so a killed process loses nothing it was given;
synced to the disk at most once a second while rows arrive, and when the
journal is folded or closed), and the journal is folded into a new Parquet
part every ``FOLD_EVERY`` seconds and when the sweep ends.  A run is
therefore on disk as soon as its chunk completes; a record cut short by a
kill, or damaged, is skipped with the rows it holds (the reader finds the
next whole record after it).

A record is its payload's length and CRC-32, then the payload: the pickle
of a list of the rows that were appended together (the runs of a chunk,
which complete together) and hold only text, integers, booleans, ``None``
and finite floats (a sweep's rows), else a row as strict JSON (NumPy
scalars as Python numbers, undefined numbers as ``None``).  A pickle is
read by an unpickler that names no class or function (and, where
``copyreg`` extension codes are registered, only if made of the opcodes of
such a list of dicts alone), and kept only if it is such rows: a journal
cannot make the reader call anything.  Pickle rather than JSON for the
common rows: a sweep appends tens of thousands, and JSON-encoding one took
several times as long; a list of them, whose column names the pickle
writes once, in a third of the time of a pickle each.  A store of version
2 kept a pickle of one row per record, and one of version 1 its journal
as JSON lines (``_journal.jsonl``): one left by a killed sweep is read as
well.

``_sweep.json`` records the store's format version and the inputs, so that
a restart with the same inputs resumes and one with other inputs is
refused.  ``_lock`` holds the process id of the one writer while a sweep
writes; a second writer is refused (a lock whose process has ended is
taken over).  ``--overwrite`` removes only a store rockslide wrote.  A
damaged part or metadata file is an error naming it; nothing is appended
to it.
"""

from __future__ import annotations

import copyreg
import io
import json
import math
import os
import pickle
import pickletools
import shutil
import struct
import time
import zlib
from itertools import chain
from operator import methodcaller
from pathlib import Path
from typing import BinaryIO

from .._procs import pid_alive
from ..errors import ParameterError

# names starting with "_" are skipped by Parquet dataset readers
META = "_sweep.json"
JOURNAL = "_journal.bin"
#: the journal of a store of version 1 (a JSON line per row), read where one is left
JOURNAL_V1 = "_journal.jsonl"
#: what comes before each journal record's payload: its length and its CRC-32
RECORD_HEAD = struct.Struct("<II")
#: every row reaches the operating system as it completes (a killed process
#: loses nothing); the disk itself is synced when a row arrives this long (s)
#: after the last sync, and at every fold and close (a sync per row would cost
#: more than a short run)
SYNC_EVERY = 1.0
#: the journal's rows go into a Parquet part this often (s): a sweep of less
#: than this writes its rows once, at close
FOLD_EVERY = 30.0
LOCK = "_lock"
FORMAT = "rockslide-store"
VERSION = 3


def read_meta(path: Path, option: str = "--out") -> dict | None:
    """The metadata of a store directory (``None`` if it has none); a damaged file is an error naming it."""
    meta = path / META
    if not meta.exists():
        return None
    try:
        data = json.loads(meta.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ParameterError(option, str(meta), f"a readable rockslide store metadata file ({type(exc).__name__})") from None
    if not isinstance(data, dict) or "inputs" not in data:
        raise ParameterError(option, str(meta), "a rockslide store metadata file (with its inputs)")
    version = data.get("version", 0)
    if data.get("format", FORMAT) != FORMAT or not isinstance(version, int) or version > VERSION:
        raise ParameterError(option, str(meta), f"a {FORMAT} of version {VERSION} or older")
    return data


def json_safe(v):
    """``v`` for strict JSON: NumPy scalars as Python ones, a non-finite number (undefined) as ``None``,
    through dicts, lists and tuples."""
    t = type(v)
    if t is float:  # the common cases first: a store writes every field of every row
        return v if math.isfinite(v) else None
    if t is str or t is int or t is bool or v is None:
        return v
    if hasattr(v, "item") and getattr(v, "shape", None) == ():  # a NumPy scalar
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: json_safe(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [json_safe(x) for x in v]
    return v


def _plain(row: dict) -> bool:
    """Whether a row has text keys and values that are text, integers, booleans,
    ``None`` or finite floats, of exactly those types (not subclasses, as NumPy's
    float64 is): what a store keeps as it is."""
    for k, v in row.items():
        t = type(v)
        if type(k) is not str or not (t is float and v - v == 0.0 or t is str or t is int or t is bool or v is None):
            return False  # (v - v is NaN for an infinite or NaN float)
    return True


_PLAIN_TYPES = frozenset({str, int, bool, float, type(None)})
_TEXT_ONLY = frozenset({str})
_is_float = float.__instancecheck__
_values = methodcaller("values")  # (of any mapping)


def _all_plain(rows: list[dict]) -> bool:
    """Whether every row is :func:`_plain`, found for all of them together (a few times faster
    than row by row: the types of all values in one pass, the floats finite if their sum is, the
    keys of each distinct set of them, a sweep's rows having one)."""
    values = list(chain.from_iterable(map(_values, rows)))
    return (
        _PLAIN_TYPES.issuperset(map(type, values))
        and all(_TEXT_ONLY.issuperset(map(type, keys)) for keys in set(map(tuple, rows)))
        and math.isfinite(sum(filter(_is_float, values)))
    )


#: the pickle protocol of the journal's rows (fixed: a store written by a newer
#: Python is read by an older one)
PICKLE_PROTOCOL = 5
#: how a record's payload begins: a pickle of this protocol, or JSON
_PICKLE_START, _JSON_START = b"\x80\x05", b'{"'
#: the opcodes of the pickle of a list of dicts (or a dict) of text, integers, floats, booleans and None
_ROW_OPCODES = frozenset(
    {"PROTO", "FRAME", "STOP", "EMPTY_DICT", "EMPTY_LIST", "MARK", "SETITEM", "SETITEMS", "APPEND", "APPENDS",
     "MEMOIZE", "BINGET", "LONG_BINGET", "SHORT_BINUNICODE", "BINUNICODE", "BINUNICODE8", "BINFLOAT", "BININT",
     "BININT1", "BININT2", "LONG1", "LONG4", "NEWTRUE", "NEWFALSE", "NONE"}
)  # fmt: skip


def _record(payload: bytes) -> bytes:
    return RECORD_HEAD.pack(len(payload), zlib.crc32(payload)) + payload


def encode_many(rows: list[dict]) -> tuple[bytes, list[dict]]:
    """Rows as journal records, and the rows as a reader of those records gets them (in order).

    Each run of consecutive plain rows is one record (their list's pickle),
    each other row a record of its own (its JSON).
    """
    if _all_plain(rows):  # (the common case, checked for all rows at once)
        clean = [dict(row) for row in rows]
        return _record(pickle.dumps(clean, protocol=PICKLE_PROTOCOL)), clean
    out: list[bytes] = []
    clean = []
    plain: list[dict] = []
    for row in rows:
        if _plain(row):
            plain.append(dict(row))
            continue
        if plain:
            out.append(_record(pickle.dumps(plain, protocol=PICKLE_PROTOCOL)))
            clean += plain
            plain = []
        payload = json.dumps({k: json_safe(v) for k, v in row.items()}).encode()
        out.append(_record(payload))
        clean.append(json.loads(payload))
    if plain:
        out.append(_record(pickle.dumps(plain, protocol=PICKLE_PROTOCOL)))
        clean += plain
    return b"".join(out), clean


def encode(row: dict) -> tuple[bytes, dict]:
    """A row as a journal record, and the row as a reader of that record gets it."""
    rec, clean = encode_many([row])
    return rec, clean[0]


class _NoGlobals(pickle.Unpickler):
    """An unpickler that names no class or function: every such lookup is refused."""

    def find_class(self, module, name):
        raise pickle.UnpicklingError(f"a journal record naming {module}.{name}")


def _decode(payload: bytes) -> list[dict] | None:
    """The rows of a record's payload, or ``None`` if it is not one :func:`encode_many` writes
    (or a store of version 2: the pickle of one row).

    A pickle puts something callable within reach only by naming it, which
    ``_NoGlobals`` refuses, or by an extension code of ``copyreg``: where any
    are registered, every opcode is checked before any is run (in Python,
    some ten times as long).
    """
    try:
        if payload.startswith(_JSON_START):
            row = json.loads(payload)
            return [row] if type(row) is dict else None
        if not payload.startswith(_PICKLE_START):
            return None
        if copyreg._extension_registry and any(op.name not in _ROW_OPCODES for op, _, _ in pickletools.genops(payload)):  # type: ignore[attr-defined]
            return None
        rows = _NoGlobals(io.BytesIO(payload)).load()
    except Exception:  # noqa: BLE001 (any malformed payload is a damaged record)
        return None
    if type(rows) is dict:
        rows = [rows]  # (version 2)
    if type(rows) is not list or not rows or not all(type(r) is dict and _plain(r) for r in rows):
        return None
    return rows


def read_records(data: bytes) -> list[dict]:
    """The rows of a journal's bytes in order; a record cut short or damaged is skipped.

    After a bad record the next whole one is found by its payload's start and
    its checksum (a kill cuts only the last record written; anything else,
    a hole left by a crash say, costs only the records it touches).  Each
    start is searched for once past the last place it was found, so that a
    read is linear in the journal's length however much of it is damaged.
    """
    rows, pos, head = [], 0, RECORD_HEAD.size
    starts = {_PICKLE_START: -1, _JSON_START: -1}  # each start's next place found (-1: not yet searched)
    while pos + head <= len(data):
        n, crc = RECORD_HEAD.unpack_from(data, pos)
        end = pos + head + n
        got = None
        if n and end <= len(data):
            payload = data[pos + head : end]
            if zlib.crc32(payload) == crc:
                got = _decode(payload)
        if got is not None:
            rows += got
            pos = end
            continue
        # the first place after pos where a record's payload may begin
        for s, at in starts.items():
            if at != len(data) and at < pos + head + 1:
                i = data.find(s, pos + head + 1)
                starts[s] = len(data) if i < 0 else i
        found = min(starts.values())
        if found == len(data):
            break
        pos = found - head
    return rows


def journal_rows(path) -> list[dict]:
    """The rows in the journal of the store at ``path`` as it is now (those of a
    version-1 journal first); none if it has no journal (not yet, or just folded)."""
    path = Path(path)
    rows = []
    try:
        lines = (path / JOURNAL_V1).read_text().splitlines()
    except FileNotFoundError:
        lines = []
    for line in lines:
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            continue  # a line cut short by a kill
    try:
        rows.extend(read_records((path / JOURNAL).read_bytes()))
    except FileNotFoundError:
        pass
    return rows


class RunStore:
    """Rows of one sweep in a directory ``path`` (conventionally ``*.parquet``)."""

    def __init__(
        self, path, inputs: dict, overwrite: bool = False, option: str = "--out", fold_every: float = FOLD_EVERY,
        key_fields: tuple = ("frequency", "amplitude"),
    ):  # fmt: skip
        self.path = Path(path)
        #: the columns that identify a run (each run is kept once)
        self.key_fields = tuple(key_fields)
        self.inputs = json.loads(json.dumps(inputs))
        self.fold_every = fold_every
        self.option = option
        self._locked = False
        if self.path.exists():
            if not self.path.is_dir():
                raise ParameterError(option, str(path), "a results directory: a file of that name is in the way (not removed)")
            old = read_meta(self.path, option)
            if old is None:
                raise ParameterError(
                    option, str(path), "a new results directory or one written by rockslide (this one is not; not removed)"
                )  # fmt: skip
            self._lock()
            if overwrite:
                for p in self.path.iterdir():
                    if p.name != LOCK:
                        shutil.rmtree(p) if p.is_dir() else p.unlink()
            else:
                if old.get("inputs") != self.inputs:
                    diff = sorted(k for k in set(old.get("inputs", {})) | set(self.inputs)
                                  if old.get("inputs", {}).get(k) != self.inputs.get(k))  # fmt: skip
                    self._unlock()
                    raise ParameterError(
                        option, str(path),
                        f"the same sweep inputs as the file holds (differs in: {', '.join(diff)}); use --overwrite to replace it",
                    )  # fmt: skip
        self.path.mkdir(parents=True, exist_ok=True)
        if not self._locked:
            self._lock()
        self._journal: BinaryIO | None = None
        self._last_fold = time.monotonic()
        self._last_sync = time.monotonic()
        #: rows this process wrote to the journal since its last fold (the journal then holds exactly them)
        self._pending: list[dict] = []
        #: every row of the store, once it has been read by load() (kept up to date by append)
        self._rows: list[dict] | None = None
        self._check_parts()
        meta = read_meta(self.path, option)
        if meta is None or meta.get("version", 0) < VERSION:
            # a new store, or an older one this version goes on with (its journal is now this version's)
            tmp = self.path / ("_" + META + ".tmp")
            tmp.write_text(json.dumps({"format": FORMAT, "version": VERSION, "inputs": self.inputs}, indent=1))
            os.replace(tmp, self.path / META)
        self.compact()

    def _lock(self) -> None:
        """Take the store's lock, or refuse if another live process holds it."""
        lock = self.path / LOCK
        for _ in range(2):
            try:
                fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            except FileExistsError:
                try:
                    pid = int(lock.read_text().strip() or "0")
                except (OSError, ValueError):
                    pid = 0
                if pid and pid != os.getpid() and pid_alive(pid):
                    raise ParameterError(
                        self.option, str(self.path), f"a store no other sweep writes to (process {pid} holds its lock)"
                    ) from None
                lock.unlink(missing_ok=True)  # a lock left by a process that has ended
                continue
            with os.fdopen(fd, "w") as fh:
                fh.write(str(os.getpid()))
            self._locked = True
            return
        raise ParameterError(self.option, str(self.path), "a store whose lock can be taken")

    def _unlock(self) -> None:
        if self._locked:
            (self.path / LOCK).unlink(missing_ok=True)
            self._locked = False

    # --- reading ------------------------------------------------------------
    def _parts(self):
        return sorted(self.path.glob("part-*.parquet"))

    def load(self) -> list[dict]:
        """All rows on disk, each run once (first occurrence kept)."""
        import pandas as pd

        rows = []
        for part in self._parts():
            try:
                rows.extend(pd.read_parquet(part).to_dict("records"))
            except Exception as exc:  # any reader error of a damaged part
                self._unlock()
                raise ParameterError(self.option, str(part), f"a readable Parquet part of the store ({type(exc).__name__})") from None
        rows.extend(journal_rows(self.path))
        out = self._once([{k: json_safe(v) for k, v in r.items()} for r in rows])
        if getattr(self, "_locked", False):
            # a writer knows its rows from now on: compact() needs not read them again
            self._rows = [dict(r) for r in out]
        return out

    def _once(self, rows: list[dict]) -> list[dict]:
        """The rows with each run once (the first row of each key)."""
        seen, out = set(), []
        for r in rows:
            k = tuple(round(r[f], 9) if isinstance(r[f], float) else r[f] for f in self.key_fields)
            if k not in seen:
                seen.add(k)
                out.append(r)
        return out

    def _check_parts(self) -> None:
        """Every part must be readable Parquet: a damaged one is named, and nothing is written."""
        import pyarrow.parquet as pq

        for part in self._parts():
            try:
                pq.ParquetFile(part)
            except Exception as exc:  # any reader error of a damaged part
                self._unlock()
                raise ParameterError(self.option, str(part), f"a readable Parquet part of the store ({type(exc).__name__})") from None

    @classmethod
    def read(cls, path, key_fields=("frequency", "amplitude")) -> list[dict]:
        """The rows of a store without opening it for writing (no lock, nothing rewritten)."""
        path = Path(path)
        if read_meta(path) is None:
            raise ParameterError("store", str(path), "a results directory written by rockslide")
        reader = cls.__new__(cls)
        reader.path, reader.key_fields, reader.option, reader._locked = path, tuple(key_fields), "store", False
        return reader.load()

    # --- writing --------------------------------------------------------------
    def _write_part(self, rows: list[dict]) -> None:
        """Write rows as the next part, atomically (temporary name, then rename)."""
        import pandas as pd

        parts = self._parts()
        n = int(parts[-1].stem.split("-")[1]) + 1 if parts else 0
        name = f"part-{n:06d}.parquet"
        tmp = self.path / ("_" + name + ".tmp")
        pd.DataFrame(rows).to_parquet(tmp, index=False)
        os.replace(tmp, self.path / name)

    def append(self, row: dict) -> None:
        self.extend([row])

    def extend(self, rows: list[dict]) -> None:
        """Append rows that completed together (a chunk's runs): written in one record, at once."""
        if not rows:
            return
        if self._journal is None:
            self._journal = open(self.path / JOURNAL, "ab")
        journal = self._journal
        # kept as the journal holds them (what a reader of the journal after a kill gets)
        rec, clean = encode_many(rows)
        journal.write(rec)
        journal.flush()
        self._pending += clean
        if self._rows is not None:
            self._rows += clean
        if time.monotonic() - self._last_sync > SYNC_EVERY:
            os.fsync(journal.fileno())
            self._last_sync = time.monotonic()
        if time.monotonic() - self._last_fold > self.fold_every:
            self.fold()

    def fold(self) -> None:
        """Move the journal's rows into a new Parquet part."""
        if self._journal is not None:
            self._journal.flush()
            os.fsync(self._journal.fileno())
            self._journal.close()
            self._journal = None
        journals = [p for p in (self.path / JOURNAL_V1, self.path / JOURNAL) if p.exists()]
        self._last_fold = time.monotonic()
        if not journals:
            return
        # the rows written since the last fold are at hand; a journal left by a killed
        # process (found at open) is read
        rows = self._pending or journal_rows(self.path)
        if rows:
            self._write_part(rows)
        # a kill between the part and this unlink only duplicates rows, which load() drops
        for p in journals:
            p.unlink()
        self._pending = []

    def compact(self) -> None:
        """Fold the journal and rewrite the parts as one, each run once.

        The new part is written before the old ones are removed, so a kill
        at any point loses nothing (it may leave duplicates, which the next
        open removes).
        """
        self.fold()
        parts = self._parts()
        if len(parts) <= 1:
            return
        self._write_part(self._once(self._rows) if self._rows is not None else self.load())
        for p in parts:
            p.unlink()

    def close(self) -> None:
        try:
            self.compact()
        finally:
            self._unlock()
