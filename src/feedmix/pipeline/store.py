"""The run folder's bookkeeping: content hashes, the lock file, the run lock, the manifest and atomic commits.

* :func:`hash_path` -- SHA-256 of a file, or of a folder's files (names and contents).
* :class:`LockFile` -- ``DIR/feedmix.lock.json``: per stage the input hashes,
  parameter values, feedmix version and output hashes of its last good run.
  Written atomically, after the stage's outputs are in place.
* :class:`RunLock` -- an exclusive lock on ``DIR/.feedmix/run.lock`` (``flock``;
  ``msvcrt.locking`` where there is no ``fcntl``, i.e. Windows): two runs on the
  same folder cannot overlap, and the operating system releases the lock when
  its holder dies (SIGKILL included), so a stale lock never blocks.  Entering it
  first *claims* the folder (:func:`claim`).
* :class:`Manifest` -- ``DIR/.feedmix/manifest.json``: every file feedmix put in
  the run folder.  Only those are ever replaced or deleted.
* :func:`commit` -- moves a stage's outputs from its staging folder into place,
  file by file, with a journal that :func:`recover` rolls back when a run died
  half-way, so the previous outputs come back.

What a run may touch (the guarantees, also in the README):

* A run writes only into a new or empty folder, or one that is already a
  feedmix run folder (it has ``DIR/.feedmix/`` or ``DIR/feedmix.lock.json``); any
  other non-empty folder is refused before anything is written.
* In the run folder feedmix replaces or deletes only the files of its
  manifest, plus its fixed top-level records (``feedmix.lock.json``,
  ``config.toml``, ``run.json``) and ``.feedmix/``.  A file of the user's
  anywhere else -- also inside an output folder such as ``ingest/`` or
  ``figures/`` -- is left alone; a user's file (or link, or folder) where a
  stage wants to write is an error naming it, raised before any of that
  stage's outputs is moved.
* Symbolic links are never followed out of the run folder: a link at any
  level of an output path (``datasets``, ``figures``, ``.feedmix/tmp`` ...) is
  refused when writing and skipped when deleting; a link is never replaced.
* Interrupted commits leave their backups only in ``DIR/.feedmix/old/``, and
  :func:`recover` looks nowhere else (and in ``DIR/.feedmix/tmp/`` for staging
  folders).
* Every file is created with the mode the umask gives (as ``open`` would),
  not the 0600 of a temporary file (:func:`feedmix.datasets.atomic_path`).
* The run folder's own records (the lock file, the manifest, the commit
  journal) are untrusted input: anyone who can write ``DIR/.feedmix/`` could
  have written them.  Each is read through :func:`feedmix.userfiles.read_text`
  (a regular file, no link, size bounded), must have feedmix's shape, and
  every path in it must name a place inside the run folder's outputs
  (:func:`record_path`: relative, no ``..``, not in ``.feedmix/``); anything
  else is a one-line :class:`RunFolderError` before a file is touched.

A folder of an earlier feedmix version has no manifest: its outputs whose
content still matches the lock file's record are adopted as feedmix's
(content-hash proof); anything else is treated as the user's.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
import stat
import time
import uuid
from pathlib import Path, PurePosixPath

from ..datasets import META_KEY, atomic_path
from ..errors import FeedmixError
from ..userfiles import MAX_TEXT_BYTES, read_text

try:
    import fcntl
except ImportError:  # Windows
    fcntl = None
    import msvcrt

LOCK_NAME = "feedmix.lock.json"
WORK = ".feedmix"
MANIFEST = "manifest.json"
JOURNAL = "commit.json"
#: Top-level files that are feedmix's in any run folder (written by the runner, not by a stage).
DEFINITION_COPY = "config.toml"
RUN_INFO = "run.json"
RECORDS = (LOCK_NAME, DEFINITION_COPY, RUN_INFO)
#: Byte the Windows lock covers: far beyond the holder text at the start, so a refused run can still read it.
_WIN_LOCK_OFFSET = 1 << 30


class RunBusyError(FeedmixError, RuntimeError):
    """Another feedmix run holds the run folder."""


class RunFolderError(FeedmixError, OSError):
    """The run folder cannot be used safely: not feedmix's, a link where feedmix writes, a user's file in the way."""


def hash_file(path: Path) -> str:
    """SHA-256 of a regular file's content."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def hash_path(path: str | Path) -> str | None:
    """SHA-256 of a file, or of a folder (relative names and contents, sorted); None when missing.

    Links are not followed: a link is hashed by its target's name, and a folder's links,
    pipes and devices are left out (what feedmix writes is regular files).
    """
    path = Path(path)
    st = _lstat(path)
    if st is None:
        return None
    if stat.S_ISLNK(st.st_mode):
        return hashlib.sha256(b"symbolic link to " + os.fsencode(os.readlink(path))).hexdigest()
    if stat.S_ISREG(st.st_mode):
        return hash_file(path)
    if stat.S_ISDIR(st.st_mode):
        h = hashlib.sha256()
        for rel in sorted(_files_under(path, "."), key=PurePosixPath):  # the order of the names' parts
            h.update(PurePosixPath(rel).as_posix().encode())
            h.update(hash_file(path / rel).encode())
        return h.hexdigest()
    return None


# ------------------------------------------------------------------------- the records, untrusted

#: Stands for a record that is not valid JSON (a write that never finished).
_GARBLED = object()


def _read_record(path: Path):
    """The JSON of one of the run folder's records; None when absent, :data:`_GARBLED` when not JSON.

    A link, a pipe, a device or a record above :data:`feedmix.userfiles.MAX_TEXT_BYTES` is a
    :class:`RunFolderError` (:func:`feedmix.userfiles.read_text`, links not followed).
    """
    if _lstat(path) is None:
        return None
    from ..errors import InputFileError

    try:
        text = read_text(path, MAX_TEXT_BYTES, follow_links=False)
    except InputFileError as exc:
        if exc.message == "file not found":
            return None
        if exc.message.startswith("not UTF-8"):
            return _GARBLED
        raise RunFolderError(f"{exc}; it is one of feedmix's records of the run folder: remove it") from None
    try:
        return json.loads(text)
    except (ValueError, RecursionError):
        return _GARBLED


def record_path(rel, record: Path, what: str, remedy: str) -> str:
    """``rel``, a path read from the run folder's record ``record``, once it names an output inside the folder.

    Relative, POSIX, no ``.`` or ``..`` part, no control character, not in ``.feedmix/``;
    else a :class:`RunFolderError` naming the record, the entry and ``remedy``.  Links on the
    way are checked where the path is used (:func:`_blocked`).
    """
    ok = isinstance(rel, str) and 0 < len(rel) < 4096 and "\\" not in rel and not any(ord(c) < 32 for c in rel)
    if ok:
        parts = rel.split("/")
        ok = (not rel.startswith("/") and all(p not in ("", ".", "..") for p in parts) and parts[0] != WORK
              and not (os.name == "nt" and ":" in rel))
    if not ok:
        shown = rel if isinstance(rel, str) else json.dumps(rel, default=str)
        raise RunFolderError(f"{record}: {what} {shown[:200]!r} is not a path inside the run folder; feedmix does "
                             f"not act on it (the record was not written by feedmix): {remedy}")
    return rel


def _records(record: Path, rels, what: str, remedy: str) -> list[str]:
    if not isinstance(rels, list):
        raise RunFolderError(f"{record}: {what} is not a list; the record was not written by feedmix: {remedy}")
    return [record_path(r, record, what, remedy) for r in rels]


class LockFile:
    """The record of each stage's last good run (``DIR/feedmix.lock.json``)."""

    #: The parts of a stage's record that are mappings (what the runner compares).
    MAPPINGS = ("params", "files", "upstream", "outputs")

    def __init__(self, root: Path):
        self.path = Path(root) / LOCK_NAME
        self.stages: dict = {}
        doc = _read_record(self.path)
        if doc is None or doc is _GARBLED:
            return  # no record, or a write that never finished: every stage counts as never run
        remedy = "remove it, and every stage runs again"
        stages = doc.get("stages") if isinstance(doc, dict) else None
        if not isinstance(stages, dict) or not all(
                isinstance(rec, dict) and all(isinstance(rec.get(k, {}), dict) for k in self.MAPPINGS)
                for rec in stages.values()):
            raise RunFolderError(f"{self.path}: not feedmix's lock file (expected {{\"stages\": {{stage: record}}}} "
                                 f"with {', '.join(self.MAPPINGS)} tables): {remedy}")
        for rec in stages.values():
            for rel in rec.get("outputs", {}):
                record_path(rel, self.path, "the output", remedy)
        self.stages = stages

    def get(self, stage: str) -> dict | None:
        return self.stages.get(stage)

    def set(self, stage: str, record: dict) -> None:
        self.stages[stage] = record
        self.save()

    def save(self) -> None:
        with atomic_path(self.path, ".json") as tmp:
            tmp.write_text(json.dumps({"stages": self.stages}, indent=2, sort_keys=True, default=str) + "\n")


# ------------------------------------------------------------------------------------- the folder

def _lstat(path: Path):
    """``os.lstat`` of ``path``, None where nothing is (also below a file: no folder, so nothing in it)."""
    try:
        return os.lstat(path)
    except (FileNotFoundError, NotADirectoryError):
        return None


def _real_dir(path: Path, what: str = "") -> Path:
    """``path`` as a real folder (created when missing); a link or a file there is a :class:`RunFolderError`."""
    st = _lstat(path)
    if st is None:
        try:
            os.mkdir(path)
        except FileExistsError:  # created meanwhile: check what it is
            return _real_dir(path, what)
        except OSError as exc:
            raise RunFolderError(f"{path}: cannot create {what or 'the folder'}: {exc.strerror}") from None
        return path
    if stat.S_ISLNK(st.st_mode):
        raise RunFolderError(f"{path}: is a symbolic link; feedmix does not follow links in a run folder "
                             "(remove the link, or give another --out)")
    if not stat.S_ISDIR(st.st_mode):
        raise RunFolderError(f"{path}: is a file where feedmix needs a folder (move it away, or give another --out)")
    return path


def is_run_folder(root: str | Path) -> bool:
    """Whether ``root`` is a feedmix run folder (it has ``.feedmix/`` or ``feedmix.lock.json``)."""
    root = Path(root)
    work = _lstat(root / WORK)
    return (work is not None and stat.S_ISDIR(work.st_mode)) or (root / LOCK_NAME).is_file()


def _make_root(root: Path) -> Path:
    try:
        root.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise RunFolderError(f"{root}: exists and is not a folder; give a folder for the run") from None
    except OSError as exc:
        raise RunFolderError(f"{root}: cannot create the folder: {exc.strerror or exc}") from None
    if not root.is_dir():
        raise RunFolderError(f"{root}: is not a folder; give a folder for the run")
    return root


def claim(root: str | Path) -> Path:
    """Make ``root`` a run folder, or refuse it: new, empty, or already a feedmix run folder.

    Creates ``root`` (and its parents) and ``root/.feedmix``.  Raises
    :class:`RunFolderError` (one line, naming the folder) when ``root`` is a
    file, lies below one, cannot be created, or is a non-empty folder that is
    not a feedmix run folder.
    """
    root = _make_root(Path(root))
    if _lstat(root / WORK) is not None:
        _real_dir(root / WORK, "feedmix's work folder")  # refuses a link or a file named .feedmix
    elif not (root / LOCK_NAME).is_file():
        try:
            entries = sorted(os.listdir(root))
        except OSError as exc:
            raise RunFolderError(f"{root}: cannot read the folder: {exc.strerror}") from None
        if entries:
            raise RunFolderError(f"{root}: not empty and not a feedmix run folder (it holds {entries[0]!r} and no "
                                 f"{WORK}/); feedmix writes only into a new or empty folder or one of its own run "
                                 "folders: give another --out")
    _real_dir(root / WORK, "feedmix's work folder")
    return root


_HELD: dict[int, tuple[int, int, int]] = {}


def held_lock_files() -> tuple:
    """``(descriptor, device, inode)`` of every run lock this process holds (pool workers drop them)."""
    return tuple(_HELD.values())


def _try_lock(fh) -> None:
    """Take the lock without waiting; :class:`BlockingIOError` when another process holds it."""
    if fcntl is not None:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        return
    fh.seek(_WIN_LOCK_OFFSET)
    try:
        msvcrt.locking(fh.fileno(), msvcrt.LK_NBLCK, 1)
    except OSError as exc:  # msvcrt reports a held lock as a plain OSError (EACCES / EDEADLOCK)
        raise BlockingIOError(str(exc)) from None
    finally:
        fh.seek(0)


def _unlock(fh) -> None:
    if fcntl is not None:
        fcntl.flock(fh.fileno(), fcntl.LOCK_UN)
        return
    fh.seek(_WIN_LOCK_OFFSET)
    msvcrt.locking(fh.fileno(), msvcrt.LK_UNLCK, 1)


class RunLock:
    """Exclusive lock on a run folder for the duration of a run (see module docstring).

    ``claim=True`` (the pipeline) first makes the folder a run folder or refuses it
    (:func:`claim`); ``claim=False`` (a command writing its own files into a folder,
    e.g. ``feedmix ingest --out``) only creates ``DIR/.feedmix/`` for the lock.
    """

    def __init__(self, root: Path, claim: bool = True):
        self.root = Path(root)
        self.path = self.root / WORK / "run.lock"
        self.claim = claim
        self.fh = None

    def __enter__(self):
        if self.claim:
            claim(self.root)
        else:
            _real_dir(_make_root(self.root) / WORK, "feedmix's work folder")
        flags = os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_BINARY", 0)
        try:
            fd = os.open(self.path, flags, 0o666)
        except OSError as exc:
            raise RunFolderError(f"{self.path}: cannot open the run lock: {exc.strerror}") from None
        self.fh = os.fdopen(fd, "r+b")
        try:
            _try_lock(self.fh)
        except BlockingIOError:
            self.fh.seek(0)
            holder = self.fh.read(200).decode("utf-8", "replace").strip() or "another process"
            self.fh.close()
            raise RunBusyError(f"{self.root}: another feedmix run is using this folder ({holder}); "
                               "wait for it to finish or use another --out") from None
        except OSError as exc:
            self.fh.close()
            raise RunFolderError(f"{self.path}: cannot lock the run folder: {exc.strerror}") from None
        st = os.fstat(fd)
        _HELD[fd] = (fd, st.st_dev, st.st_ino)
        self.fh.seek(0)
        self.fh.truncate()
        self.fh.write(f"pid {os.getpid()} since {time.strftime('%Y-%m-%d %H:%M:%S')}".encode())
        self.fh.flush()
        return self

    def __exit__(self, *exc):
        _HELD.pop(self.fh.fileno(), None)
        with contextlib.suppress(OSError):
            _unlock(self.fh)
        self.fh.close()


def lock_if_run_folder(folder: str | Path):
    """The run lock of ``folder`` when it is a feedmix run folder, else nothing (a plain output folder).

    For the commands that write into a folder of their own choosing (``feedmix ingest``,
    ``feedmix fuse``): into a run folder they write only while no run uses it.
    """
    folder = Path(folder)
    return RunLock(folder, claim=False) if is_run_folder(folder) else contextlib.nullcontext()


def refuse_foreign_outputs(root: str | Path, names, csv_header: str | None = None, option: str = "--out") -> None:
    """Refuse, before anything is written, to replace a file that feedmix did not write.

    For the commands that write named files into a folder of the user's choosing
    (``feedmix ingest``, ``feedmix fuse``, ``feedmix simulate --out``, ``feedmix paper --csv``):
    each of ``names`` (relative to ``root``) may be replaced only when it is absent, listed in
    the run folder's manifest, or one of feedmix's outputs by its content
    (:func:`written_by_feedmix`; a CSV: its first line is ``csv_header``).  A link is
    never replaced.  Raises :class:`RunFolderError` naming the first such file.
    """
    root = Path(root)
    listed = Manifest.load(root).files if is_run_folder(root) else set()
    for name in names:
        path = root / name
        st = _lstat(path)
        if st is None or Path(name).as_posix() in listed:
            continue
        if stat.S_ISLNK(st.st_mode) or not stat.S_ISREG(st.st_mode) or not written_by_feedmix(path, csv_header):
            raise RunFolderError(f"{path}: exists and was not written by feedmix; feedmix does not replace "
                                 f"your files: move it away or give another {option}")


def written_by_feedmix(path: Path, csv_header: str | None = None) -> bool:
    """Whether ``path`` is one of feedmix's outputs by its content.

    A Parquet file with feedmix's schema key (:data:`feedmix.datasets.META_KEY`), a JSON object
    with ``feedmix_version`` (fusion.json), an ingestion report ``<stem>.ingest.json`` beside
    its feedmix log ``<stem>.parquet``, or a CSV whose first line is ``csv_header`` (the
    columns feedmix writes there).
    """
    path = Path(path)
    if path.name.endswith(".ingest.json"):
        return written_by_feedmix(path.with_name(path.name[:-len(".ingest.json")] + ".parquet"))
    try:
        if path.suffix == ".parquet":
            import pyarrow.parquet as pq

            return META_KEY in (pq.read_schema(path).metadata or {})
        if path.suffix == ".csv" and csv_header is not None:
            with open(path, "rb") as fh:
                return fh.readline(len(csv_header) + 3).decode("utf-8", "replace").rstrip("\r\n") == csv_header
        if path.suffix == ".json":
            with open(path, "rb") as fh:
                doc = json.loads(fh.read(1 << 24))
            return isinstance(doc, dict) and "feedmix_version" in doc
    except (OSError, ValueError, TypeError):
        return False
    return False


def staging_dir(root: Path, stage: str) -> Path:
    """A fresh folder under ``DIR/.feedmix/tmp`` for a stage to write its outputs into."""
    tmp = _real_dir(_real_dir(Path(root) / WORK, "feedmix's work folder") / "tmp", "the staging folder")
    d = tmp / f"{stage}-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    d.mkdir()
    return d


# ----------------------------------------------------------------------------------- the manifest

def _under(rel: str, top: str) -> bool:
    return rel == top or rel.startswith(top + "/")


class Manifest:
    """The files feedmix wrote in a run folder, as relative POSIX paths (``DIR/.feedmix/manifest.json``)."""

    def __init__(self, root: Path, files=()):
        self.root = Path(root)
        self.path = self.root / WORK / MANIFEST
        self.files: set[str] = set(files)

    @classmethod
    def load(cls, root: Path) -> "Manifest":
        """The manifest of ``root``; for a folder of an older feedmix, the recorded outputs still as recorded."""
        man = cls(root)
        doc = _read_record(man.path)
        if isinstance(doc, dict) and "files" in doc:
            man.files = set(_records(man.path, doc["files"], "the entry",
                                     "remove it; feedmix rebuilds it from the lock file"))
            return man
        # absent or unreadable: rebuilt from the lock file, as for an older folder
        for rec in LockFile(root).stages.values():
            for rel, h in (rec.get("outputs") or {}).items():
                if h and hash_path(man.root / rel) == h:
                    man.files.update(_files_under(man.root, rel))
        return man

    def under(self, top: str) -> set[str]:
        return {f for f in self.files if _under(f, top)}

    def save(self) -> None:
        with atomic_path(self.path, ".json") as tmp:
            tmp.write_text(json.dumps({"files": sorted(self.files)}, indent=1) + "\n")


def _files_under(base: Path, rel: str) -> list[str]:
    """Regular files at or below ``base/rel`` as paths relative to ``base``, links not followed."""
    top = base / rel
    st = _lstat(top)
    if st is None or stat.S_ISLNK(st.st_mode):
        return []
    if stat.S_ISREG(st.st_mode):
        return [rel]
    out = []
    for dirpath, dirnames, filenames in os.walk(top):  # os.walk does not descend into linked folders
        here = PurePosixPath(Path(dirpath).relative_to(base).as_posix())
        out.extend(str(here / n) for n in filenames if stat.S_ISREG(os.lstat(Path(dirpath) / n).st_mode))
    return out


def _dirs_under(base: Path, rel: str) -> list[str]:
    top = base / rel
    if not top.is_dir() or top.is_symlink():
        return []
    return [Path(d).relative_to(base).as_posix() for d, _, _ in os.walk(top)]


def _blocked(root: Path, rel: str) -> str | None:
    """Why ``root/rel`` cannot be reached without following a link or crossing a file (None when it can)."""
    cur = root
    for part in PurePosixPath(rel).parts[:-1]:
        cur = cur / part
        st = _lstat(cur)
        if st is None:
            return None
        if stat.S_ISLNK(st.st_mode):
            return f"{cur}: is a symbolic link; feedmix does not write or delete through links in a run folder"
        if not stat.S_ISDIR(st.st_mode):
            return f"{cur}: is a file where feedmix needs a folder"
    return None


def _make_parents(root: Path, rel: str) -> Path:
    cur = root
    for part in PurePosixPath(rel).parts[:-1]:
        cur = _real_dir(cur / part)
    return root / rel


def _prune_dirs(root: Path, rels, stop: Path) -> None:
    """Remove the folders of ``rels`` that are now empty, deepest first, never ``stop`` or above it (nor through a link)."""
    dirs = {p for r in rels for p in (root / r).parents if stop in p.parents}
    for d in sorted(dirs, key=lambda p: len(p.parts), reverse=True):
        st = _lstat(d)
        if st is not None and stat.S_ISDIR(st.st_mode) and _blocked(root, d.relative_to(root).as_posix()) is None:
            with contextlib.suppress(OSError):
                os.rmdir(d)  # only an empty folder


# --------------------------------------------------------------------------------------- commits

def _write_journal(root: Path, journal: dict) -> None:
    with atomic_path(root / WORK / JOURNAL, ".json") as tmp:
        tmp.write_text(json.dumps(journal) + "\n")


def commit(stage_dir: Path, root: Path, outputs: list[str]) -> None:
    """Move each output (a path relative to both folders) from ``stage_dir`` into ``root``.

    Every file of an output is moved on its own; a file the stage no longer
    makes is deleted only when the manifest says feedmix wrote it.  Before
    anything moves, every target is checked (no link on the way, no file of
    the user's in the way: :class:`RunFolderError`).  The files being replaced
    go to ``DIR/.feedmix/old/`` first, and a journal (``DIR/.feedmix/commit.json``)
    records the step, so that :func:`recover` restores them if the run dies
    before the commit is complete.
    """
    stage_dir, root = Path(stage_dir), Path(root)
    man = Manifest.load(root)
    new, dirs, displaced = [], [], []
    for rel in outputs:
        produced = _files_under(stage_dir, rel)
        dirs += _dirs_under(stage_dir, rel)
        for f in produced:
            why = _blocked(root, f)
            st = _lstat(root / f)
            if why is None and st is not None and not (stat.S_ISREG(st.st_mode) and (
                    f in man.files or written_by_feedmix(root / f))):  # by content: the manifest may be lost
                kind = ("a symbolic link" if stat.S_ISLNK(st.st_mode) else
                        "a folder" if stat.S_ISDIR(st.st_mode) else "a file feedmix did not write")
                why = f"{root / f}: is {kind}; feedmix replaces only its own files (move it away)"
            if why:
                raise RunFolderError(why)
            if st is not None:
                displaced.append(f)
        new += produced
        keep = set(produced)
        for f in sorted(man.under(rel) - keep):  # feedmix's files the stage no longer makes
            st = _lstat(root / f)
            if _blocked(root, f) is None and st is not None and stat.S_ISREG(st.st_mode):
                displaced.append(f)
    for d in dirs:
        why = _blocked(root, d + "/x")
        if why:
            raise RunFolderError(why)
    backup = _backup(root, stage_dir.name)
    journal = {"stage_dir": stage_dir.name, "backup": backup.relative_to(root).as_posix(), "install": new,
               "displaced": displaced, "state": "backup"}
    _real_dir(_real_dir(root / WORK / "old") / stage_dir.name, "the backup folder")
    _write_journal(root, journal)
    man.files |= set(new)  # a superset while the commit runs: never less than what is on disk
    man.save()
    for f in displaced:
        os.replace(root / f, _make_parents(backup, f))
    _write_journal(root, {**journal, "state": "install"})
    for d in dirs:
        _make_parents(root, d + "/x")
    for f in new:
        os.replace(stage_dir / f, _make_parents(root, f))
    removed = set(displaced) - set(new)
    man.files -= removed
    man.save()
    _write_journal(root, {**journal, "state": "done"})
    _prune_dirs(root, removed, root)
    _finish(root, journal)
    shutil.rmtree(stage_dir, ignore_errors=True)


def _backup(root: Path, stage_dir: str) -> Path:
    """Where a commit keeps the files it displaces (always below ``DIR/.feedmix/old/``)."""
    return root / WORK / "old" / stage_dir


def _journal(root: Path, doc) -> dict:
    """The commit journal ``doc`` once its shape and every path in it are feedmix's (:func:`record_path`)."""
    path = root / WORK / JOURNAL
    remedy = "remove it (an interrupted commit it describes is then not rolled back)"
    name = doc.get("stage_dir") if isinstance(doc, dict) else None
    if (not isinstance(name, str) or not name or name in (".", "..") or "/" in name or "\\" in name
            or doc.get("state") not in ("backup", "install", "done")):
        raise RunFolderError(f"{path}: not feedmix's commit journal (expected stage_dir, state, backup, install, "
                             f"displaced): {remedy}")
    if doc.get("backup") != _backup(root, name).relative_to(root).as_posix():
        raise RunFolderError(f"{path}: the backup {str(doc.get('backup'))[:200]!r} is not "
                             f"{WORK}/old/{name}; feedmix does not act on it: {remedy}")
    return {**doc, "install": _records(path, doc.get("install"), "the installed file", remedy),
            "displaced": _records(path, doc.get("displaced"), "the displaced file", remedy)}


def _finish(root: Path, journal: dict) -> None:
    backup = _backup(root, journal["stage_dir"])
    if backup.is_dir() and not backup.is_symlink():
        shutil.rmtree(backup, ignore_errors=True)
    (root / WORK / JOURNAL).unlink(missing_ok=True)


def _roll_back(root: Path, journal: dict) -> str:
    """Undo an interrupted commit: take out what it installed, put back what it displaced."""
    backup = _backup(root, journal["stage_dir"])
    if journal["state"] == "install":
        for f in journal["install"]:
            st = _lstat(root / f)
            if _blocked(root, f) is None and st is not None and stat.S_ISREG(st.st_mode):
                os.unlink(root / f)
    for f in journal["displaced"]:
        st = _lstat(backup / f)
        if (st is not None and stat.S_ISREG(st.st_mode) and _blocked(backup, f) is None and _blocked(root, f) is None
                and _lstat(root / f) is None):
            os.replace(backup / f, _make_parents(root, f))
    _prune_dirs(root, journal["install"], root)
    return f"rolled back the interrupted commit of {journal['stage_dir']}"


def recover(root: Path) -> list[str]:
    """Undo what a killed run left half-done: roll back an interrupted commit, drop staging folders.

    Looks only in ``DIR/.feedmix/`` (the journal, ``old/``, ``tmp/``) and at the
    temporary names of the top-level records.  Returns a line per repair, for
    the verbose log.  Call with the run lock held.
    """
    root = Path(root)
    work = _real_dir(root / WORK, "feedmix's work folder")
    LockFile(root)  # the records are checked before anything is done (a RunFolderError when not feedmix's)
    if _lstat(work / MANIFEST) is not None:
        Manifest.load(root)
    notes = []
    journal = _read_record(work / JOURNAL)
    if journal is _GARBLED:
        journal = None  # a journal write that never finished: its commit had not moved anything yet
        (work / JOURNAL).unlink(missing_ok=True)
    if journal is not None:
        journal = _journal(root, journal)
        if journal.get("state") in ("backup", "install"):
            notes.append(_roll_back(root, journal))
        _finish(root, journal)
        man = Manifest.load(root)
        man.files |= set(journal.get("displaced", ()))  # feedmix's files put back: feedmix's again
        man.files = {f for f in man.files if (st := _lstat(root / f)) is not None and stat.S_ISREG(st.st_mode)}
        man.save()
    for name in ("tmp", "old"):
        area = work / name
        if _lstat(area) is None:
            continue
        _real_dir(area, "feedmix's staging folder")  # refuses a link: its target's folders are not feedmix's
        for d in area.iterdir():
            if d.is_symlink() or not d.is_dir():
                d.unlink()  # the link itself, never what it points to
            else:
                shutil.rmtree(d, ignore_errors=True)
            if name == "tmp":
                notes.append(f"removed the staging folder {d.name} of an interrupted run")
    for name in (*RECORDS, MANIFEST, JOURNAL):  # temporary files of record writes that never finished
        where = work if name in (MANIFEST, JOURNAL) else root
        for f in where.glob(f".{name}.*"):
            if not f.is_dir():
                f.unlink(missing_ok=True)
    return notes
