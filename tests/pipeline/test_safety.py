"""Runs that cannot hurt (issue 16): each test plays the attack, then checks the promise.

* a killed run leaves no worker behind and the next run is not refused;
* only what feedmix wrote is replaced or deleted; a foreign folder is refused;
* links are never followed out of the run folder; recovery looks only in ``.feedmix/``;
* outputs honour the umask; the run lock works without ``fcntl``;
* names, sizes and values a user can type are refused before anything is written.
"""

import json
import multiprocessing
import os
import shutil
import signal
import stat
import subprocess
import sys
import textwrap
import threading
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import pytest
from click.testing import CliRunner

from feedmix.cli import main
from feedmix.config import PATH_KEYS
from feedmix.datasets import OutputError, atomic_path
from feedmix.pipeline import run
from feedmix.pipeline import store
from feedmix.pipeline.executors import LocalExecutor
from feedmix.pipeline.runner import definition_conflicts
from feedmix.pipeline.stages import STAGE_NAMES
from feedmix.pipeline.store import LockFile, Manifest, RunFolderError, RunLock, commit, hash_path, recover

from .conftest import ROOT, SMALL, quick
from .test_crash import intact

LINUX = sys.platform.startswith("linux")


def cli(*args):
    """``feedmix ARGS`` in this process: (exit code, output lines but the warnings).

    Warnings (e.g. the fusion's model-form warning on the synthetic log) print at every
    verbosity; the promises checked here are about the error line.
    """
    res = CliRunner().invoke(main, [str(a) for a in args])
    return res.exit_code, [ln for ln in res.output.strip().splitlines() if not ln.startswith("feedmix: warning:")]


def pipeline_args(project, out, *sets):
    return ["pipeline", "run", "--config", project / "pipelines" / "default.toml", "--out", out, "-q",
            *sum((["-S", s] for s in [*SMALL, *sets]), [])]


def snapshot(folder: Path) -> dict:
    """Every entry below ``folder`` (links not followed): relative name -> content hash, link target or 'dir'."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(folder):
        for n in dirnames + filenames:
            p = Path(dirpath) / n
            rel = p.relative_to(folder).as_posix()
            out[rel] = ("link " + os.readlink(p) if p.is_symlink() else "dir" if p.is_dir() else hash_path(p))
    return out


# ------------------------------------------------------------------------------- killed runs

def run_processes(pgid: int) -> list[int]:
    """Live processes of a process group (zombies are dead: an orphan's zombie waits for init to reap it)."""
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] not in "ZX":
            pids.append(int(entry.name))
    return pids


@pytest.fixture(scope="module")
def two_log_project(tmp_path_factory):
    """A project with two field logs and a finished small run (``run/``), to copy per test."""
    base = tmp_path_factory.mktemp("killed")
    for name in ("pipelines", "data"):
        shutil.copytree(ROOT / name, base / name)
    shutil.copyfile(base / "data" / "field_log_synthetic.csv", base / "data" / "second_log.csv")
    res = subprocess.run(kill_cmd(base, base / "run"), capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    return base


def kill_cmd(project, out, *extra):
    return [sys.executable, "-m", "feedmix.cli", "pipeline", "run", "--config",
            str(project / "pipelines" / "default.toml"), "--out", str(out), "--jobs", "2", "--sensors",
            str(project / "data" / "second_log.csv"), *sum((["-S", s] for s in SMALL), []), *extra]


# gain: a Monte Carlo long enough to be killed in (about 5 s on 2 workers); fuse: two logs, one task each
KILLS = [("gain", signal.SIGKILL, 0.0), ("gain", signal.SIGKILL, 1.5), ("gain", signal.SIGTERM, 0.5),
         ("fuse", signal.SIGKILL, 0.0), ("fuse", signal.SIGKILL, 0.6), ("fuse", signal.SIGTERM, 0.3)]


@pytest.mark.slow
@pytest.mark.skipif(not LINUX, reason="finds the run's processes in /proc")
@pytest.mark.parametrize("stage, sig, delay", KILLS)
def test_killed_run_leaves_no_process_and_next_run_completes(two_log_project, tmp_path, stage, sig, delay):
    project = tmp_path / "p"
    shutil.copytree(two_log_project, project, symlinks=True)
    out = project / "run"
    sets = ["-S", "study.monte_carlo_samples=240"] if stage == "gain" else []
    extra = ["--from", stage, "-v", *sets]
    proc = subprocess.Popen(kill_cmd(project, out, *extra), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)  # its own process group: pgid = its pid
    index = STAGE_NAMES.index(stage) + 1
    for line in proc.stderr:  # the attack: wait until the stage runs and its workers are up, then kill
        head = f"[{index}/{len(STAGE_NAMES)}] {stage} ... "
        if line.startswith(head) and not line[len(head):].startswith(("up to date", "done", "skipped")):
            break  # the line a stage prints when it starts
    else:
        pytest.fail(f"the run ended before stage {stage} started (exit {proc.wait()})")
    threading.Thread(target=proc.stderr.read, daemon=True).start()  # keep the pipe from filling
    deadline = time.monotonic() + 30
    while len(run_processes(proc.pid)) < 3 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert len(run_processes(proc.pid)) >= 3, "the run started no pool of 2 workers"
    time.sleep(delay)
    proc.send_signal(sig)
    proc.wait()
    # the promise: within 5 s no process of the run remains
    deadline = time.monotonic() + 5
    while run_processes(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    left = run_processes(proc.pid)
    for pid in left:  # do not leave them to the other tests
        os.kill(pid, signal.SIGKILL)
    assert not left, f"{len(left)} process(es) of the killed run still alive 5 s after {sig.name}"
    # ... and the next run on that folder is not refused and completes
    before = LockFile(out).get(stage)["finished"]
    # (gain: the new sample count re-runs it; fuse: forced again)
    res = subprocess.run(kill_cmd(project, out, *(sets or ["--from", "fuse"])), capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, res.stderr
    lock = intact(out)
    assert lock.get("gain")["params"]["study.monte_carlo_samples"] == (240 if sets else 16)
    assert lock.get(stage)["finished"] != before  # the killed stage ran again, to the end (first run: > 5 s ago)
    assert set(lock.stages) == {"simulate", "wear", "gain", "contact", "ingest", "fuse", "report"}  # no [fleet]


@pytest.mark.skipif(not LINUX, reason="reads /proc/self/fd")
def test_pool_workers_do_not_hold_the_run_lock(tmp_path):
    with RunLock(tmp_path / "run") as lock:
        inode = os.stat(lock.path).st_ino
        # the attack: a plain forked pool inherits the lock's descriptor (it keeps the flock alive)
        if multiprocessing.get_start_method() == "fork":
            with ProcessPoolExecutor(2) as plain:
                assert any(plain.map(descriptors_on, [inode] * 2))
        # the promise: feedmix's workers hold none
        with LocalExecutor(2) as pool:
            assert list(pool.map(descriptors_on, [inode] * 4)) == [0] * 4


def descriptors_on(inode: int) -> int:
    """How many of this process's descriptors refer to the file with ``inode`` (runs in a worker)."""
    n = 0
    for fd in os.listdir("/proc/self/fd"):
        try:
            n += os.stat(int(fd)).st_ino == inode
        except OSError:
            pass
    return n


@pytest.mark.slow
def test_run_lock_without_fcntl(tmp_path):
    """Windows has no fcntl: the lock falls back to msvcrt.locking (here a stand-in built on lockf)."""
    script = textwrap.dedent(f"""
        import fcntl, importlib, os, sys, types
        import feedmix.pipeline  # everything else first: some modules look for msvcrt to detect Windows
        sys.modules.pop("feedmix.pipeline.store")
        sys.modules["fcntl"] = None  # 'import fcntl' now fails, as on Windows
        fake = types.ModuleType("msvcrt")
        fake.LK_NBLCK, fake.LK_UNLCK = 2, 0
        def locking(fd, mode, n):  # msvcrt.locking: n bytes from the current position, OSError when held
            pos = os.lseek(fd, 0, os.SEEK_CUR)
            fcntl.lockf(fd, fcntl.LOCK_EX | fcntl.LOCK_NB if mode == 2 else fcntl.LOCK_UN, n, pos, 0)
        fake.locking = locking
        sys.modules["msvcrt"] = fake
        store = importlib.import_module("feedmix.pipeline.store")
        assert store.fcntl is None
        try:
            with store.RunLock({str(tmp_path / "run")!r}):
                print("locked", flush=True)
                sys.stdin.readline()
        except store.RunBusyError as exc:
            print("busy", exc, flush=True)
    """)
    holder = subprocess.Popen([sys.executable, "-c", script], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                              text=True)
    assert holder.stdout.readline().strip() == "locked"
    second = subprocess.run([sys.executable, "-c", script], input="\n", capture_output=True, text=True, timeout=60)
    assert second.stdout.startswith("busy") and "another feedmix run is using this folder (pid" in second.stdout, \
        second.stdout + second.stderr
    holder.communicate("\n", timeout=60)
    third = subprocess.run([sys.executable, "-c", script], input="\n", capture_output=True, text=True, timeout=60)
    assert third.stdout.strip() == "locked", third.stderr


# ------------------------------------------------------------------- only what feedmix wrote

@pytest.mark.slow
def test_user_files_in_output_folders_survive_runs(done):
    project, out, _ = done
    # the attack: an input log kept in DIR/ingest/, a user's figure and notes inside output folders
    log = out / "ingest" / "my_log.csv"
    shutil.copyfile(project / "data" / "field_log_synthetic.csv", log)
    mine = {log: log.read_bytes(), out / "figures" / "my_plot.png": b"\x89PNG mine",
            out / "datasets" / "gain" / "notes.txt": b"keep me", out / "notes.feedmix-old-1234": b"not a backup",
            out / "datasets" / "x.feedmix-old-ab": b"nor this"}
    for p, data in mine.items():
        p.write_bytes(data)
    quick(project, out, sensors=[log], force=True)
    # feedmix's own outputs were replaced (the second log's datasets and figures exist) ...
    assert (out / "datasets" / "logs" / "log=my_log" / "part-0.parquet").is_file()
    assert (out / "figures" / "my_log_spectra.png").is_file()
    # ... the user's files are untouched
    for p, data in mine.items():
        assert p.read_bytes() == data, p
    # a log dropped from the run: its outputs go, the user's files stay
    quick(project, out)
    assert not (out / "datasets" / "logs" / "log=my_log").exists()
    assert not (out / "figures" / "my_log_spectra.png").exists()
    assert not (out / "ingest" / "my_log.ingest.json").exists()
    for p, data in mine.items():
        assert p.read_bytes() == data, p


@pytest.mark.parametrize("how", ["cli", "api"])
def test_non_empty_folder_that_is_not_a_run_folder_is_refused(project, how):
    out = project / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("years of work")
    (out / "ingest").mkdir()
    (out / "ingest" / "log.csv").write_text("t,a\n")
    before = snapshot(out)
    if how == "cli":
        code, lines = cli(*pipeline_args(project, out))
        assert code == 2 and len(lines) == 1, lines
        assert "not empty and not a feedmix run folder" in lines[0] and str(out) in lines[0]
    else:
        with pytest.raises(RunFolderError, match="not empty and not a feedmix run folder"):
            quick(project, out)
    assert snapshot(out) == before  # nothing written, not even .feedmix/


def test_empty_and_new_folders_are_accepted(tmp_path):
    (tmp_path / "empty").mkdir()
    for out in (tmp_path / "empty", tmp_path / "new" / "deeper"):
        with RunLock(out):
            pass
        assert store.is_run_folder(out)


@pytest.mark.parametrize("out_of", ["file", "proc"])
def test_run_folder_below_a_file_or_in_proc_is_one_line(tmp_path, out_of):
    if out_of == "proc" and not LINUX:
        pytest.skip("no /proc")
    (tmp_path / "plain.txt").write_text("x")
    root = tmp_path / "plain.txt" / "run" if out_of == "file" else Path("/proc/feedmix-run")
    with pytest.raises(RunFolderError, match="cannot create the folder"):
        store.claim(root)
    with pytest.raises(RunFolderError, match="exists and is not a folder"):
        store.claim(tmp_path / "plain.txt")


# ------------------------------------------------------------------------------------ links

@pytest.mark.slow
@pytest.mark.parametrize("link", ["datasets", "figures", "datasets/gain", ".feedmix/tmp"])
def test_links_in_the_run_folder_are_not_followed(done, tmp_path, link):
    project, out, _ = done
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "precious").mkdir()
    (elsewhere / "precious" / "data.bin").write_bytes(b"\0" * 64)
    (elsewhere / "part-0.parquet").write_bytes(b"not feedmix's")
    target = out / link
    if target.exists():
        shutil.copytree(target, elsewhere, dirs_exist_ok=True)
        shutil.rmtree(target)
    target.symlink_to(elsewhere, target_is_directory=True)
    before = snapshot(elsewhere)
    # the attack: a forced run would delete and write through the link
    code, lines = cli(*pipeline_args(project, out), "--force")
    lines = [line for line in lines if not line.startswith("feedmix: warning:")]  # the fusion's, with -q too
    assert code == 2 and len(lines) == 1, lines
    assert "symbolic link" in lines[0] and str(target) in lines[0]
    assert snapshot(elsewhere) == before
    assert target.is_symlink()  # the link is the user's: not removed either


# ------------------------------------------------------------------------------- commit unit

def stage(tmp_path, name, files: dict) -> Path:
    d = tmp_path / "stages" / name
    for rel, text in files.items():
        (d / rel).parent.mkdir(parents=True, exist_ok=True)
        (d / rel).write_text(text)
    return d


def test_commit_refuses_a_user_file_in_the_way_and_moves_nothing(tmp_path):
    root = tmp_path / "run"
    store.claim(root)
    commit(stage(tmp_path, "one", {"out/a.txt": "1"}), root, ["out"])
    (root / "out" / "b.txt").write_text("the user's")  # the stage now wants to write b.txt
    before = snapshot(root)
    with pytest.raises(RunFolderError, match=r"b.txt: is a file feedmix did not write"):
        commit(stage(tmp_path, "two", {"out/a.txt": "2", "out/b.txt": "2"}), root, ["out"])
    assert snapshot(root) == before


class Killed(BaseException):
    """Stands in for SIGKILL: nothing after it runs."""


def test_interrupted_commit_is_rolled_back_at_every_step(tmp_path, monkeypatch):
    first = {"out/keep.txt": "old", "out/change.txt": "old", "out/sub/gone.txt": "old", "top.json": "{}"}
    second = {"out/keep.txt": "old", "out/change.txt": "new", "out/sub2/new.txt": "new", "top.json": "[]"}
    real_replace = os.replace
    step = 0
    while True:
        step += 1
        root = tmp_path / f"run{step}"
        store.claim(root)
        commit(stage(tmp_path, f"a{step}", first), root, ["out", "top.json"])
        (root / "out" / "user.txt").write_text("the user's")
        good = snapshot(root)
        calls = []

        def replace(src, dst, _calls=calls, _n=step):
            _calls.append(dst)
            if len(_calls) == _n:
                raise Killed
            return real_replace(src, dst)

        monkeypatch.setattr(os, "replace", replace)
        try:
            commit(stage(tmp_path, f"b{step}", second), root, ["out", "top.json"])
            finished = True
        except Killed:
            finished = False
        monkeypatch.setattr(os, "replace", real_replace)
        if finished:
            break
        recover(root)
        got = snapshot(root)
        got = {k: v for k, v in got.items() if not k.startswith(".feedmix")}
        assert got == {k: v for k, v in good.items() if not k.startswith(".feedmix")}, f"killed at step {step}"
        assert Manifest.load(root).files == set(first)
        assert not list((root / ".feedmix" / "old").iterdir())
        # and the next commit completes
        commit(stage(tmp_path, f"c{step}", second), root, ["out", "top.json"])
        assert (root / "out" / "change.txt").read_text() == "new" and not (root / "out" / "sub").exists()
        assert (root / "out" / "user.txt").read_text() == "the user's"
    assert step > 8  # every move of the commit (and of its journal and manifest) was a kill point


def test_folder_of_an_older_feedmix_adopts_its_recorded_outputs(done):
    project, out, _ = done
    (out / ".feedmix" / "manifest.json").unlink()  # as an older feedmix left it
    man = Manifest.load(out)
    assert "report.html" in man.files and "datasets/gain/part-0.parquet" in man.files
    (out / "datasets" / "wear" / "mine.txt").write_text("added later")  # no longer as recorded: not adopted
    man = Manifest.load(out)
    assert not man.under("datasets/wear") and "datasets/gain/part-0.parquet" in man.files


# ----------------------------------------------------------------------------- file modes

@pytest.mark.skipif(os.name == "nt", reason="POSIX file modes")
@pytest.mark.parametrize("umask", [0o022, 0o002, 0o077])
def test_outputs_honour_the_umask(tmp_path, umask):
    old = os.umask(umask)
    try:
        with atomic_path(tmp_path / "x.json") as tmp:
            tmp.write_text("{}")
    finally:
        os.umask(old)
    assert stat.S_IMODE(os.stat(tmp_path / "x.json").st_mode) == 0o666 & ~umask


@pytest.mark.slow
@pytest.mark.skipif(os.name == "nt", reason="POSIX file modes")
def test_run_outputs_are_readable_by_the_group(project):
    old = os.umask(0o002)  # a shared folder
    try:
        out = project / "run"
        quick(project, out)
    finally:
        os.umask(old)
    files = [p for p in out.rglob("*") if p.is_file() and ".feedmix" not in p.parts]
    assert len(files) > 20
    modes = {p.relative_to(out).as_posix(): stat.S_IMODE(p.stat().st_mode) for p in files}
    assert set(modes.values()) == {0o664}, modes


@pytest.mark.slow
def test_long_names_get_a_short_temporary_name(project, tmp_path):
    name = "l" * 240 + ".csv"  # 244 characters: the old '.NAME.XXXXXXXX.tmp' exceeded 255
    with atomic_path(tmp_path / name) as tmp:
        assert len(tmp.name) < 120
        tmp.write_text("x")
    assert (tmp_path / name).read_text() == "x"
    # a field log of that name goes through the whole pipeline
    log = project / "data" / name
    shutil.copyfile(project / "data" / "field_log_synthetic.csv", log)
    out = project / "run"
    quick(project, out, "sensors.logs=[]", sensors=[log])
    assert (out / "ingest" / f"{log.stem}.ingest.json").is_file()
    assert (out / "figures" / f"{log.stem}_spectra.png").is_file()


@pytest.mark.parametrize("where", ["below a file", "in /proc", "onto a folder"])
def test_outputs_where_they_cannot_go_are_one_line(tmp_path, where):
    if where == "in /proc" and not LINUX:
        pytest.skip("no /proc")
    (tmp_path / "plain").write_text("x")
    (tmp_path / "folder.json").mkdir()
    path = {"below a file": tmp_path / "plain" / "x.json", "in /proc": Path("/proc/feedmix-x.json"),
            "onto a folder": tmp_path / "folder.json"}[where]
    with pytest.raises(OutputError, match=r"cannot be written: "):
        with atomic_path(path) as tmp:
            tmp.write_text("{}")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["folder.json", "plain"]
    if where == "below a file":  # and through the CLI: one line, exit 2
        code, lines = cli("simulate", "--duration", "1", "--out", tmp_path / "plain" / "x.parquet")
        assert code == 2 and lines == [f"feedmix: error: {tmp_path / 'plain' / 'x.parquet'}: cannot be written: "
                                       f"{tmp_path / 'plain'} is a file, not a folder"]


# ------------------------------------------------------------------ names become folder names

@pytest.mark.parametrize("toml_name, rule", [  # the name as a TOML string, the rule the message states
    ('"x/' + "../" * 6 + 'escaped"', "must not contain '/'"), ('".."', "must not contain '..'"),
    (r'"a\\b"', r"must not contain '\\'"), (r'"a\u0000b"', r"control character '\x00'"),
    (r'"two\nlines"', r"control character '\n'"), ('"a%25b"', "must not contain '%'"),
    ('"' + "n" * 101 + '"', "at most 100"),
])
@pytest.mark.parametrize("kind", ["phase", "design"])
def test_names_that_become_folders_are_checked(project, kind, toml_name, rule):
    """A phase or design name with '/', '..' ... wrote outside the run folder; now refused before any write."""
    cfg = project / "pipelines" / "hostile.toml"
    if kind == "phase":
        text = (project / "pipelines" / "default.toml").read_text()
        cfg.write_text(text.replace('name = "loading"', f"name = {toml_name}", 1))
        key = "phase 1 ("
    else:
        cfg.write_text(f'[pipeline]\nbase = "default.toml"\n[study]\nimproved = {toml_name}\n'
                       f"[designs.{toml_name}]\nwindings = [{{mass_share = 1.0, radius = 0.3}}]\n")
        key = "design '"
    out = project / "run"
    before = snapshot(project)
    code, lines = cli("pipeline", "run", "--config", cfg, "--out", out)
    assert code == 2 and len(lines) == 1, lines
    assert str(cfg) in lines[0] and key in lines[0] and rule in lines[0], lines[0]
    assert snapshot(project) == before and not (project.parent / "escaped").exists()  # nothing written anywhere


# -------------------------------------------------------------------------------- bounded sizes

PHASE = 'name="a", omega=3.14, mass_start=4000, V=0, f=0.5, source="test"'


@pytest.mark.parametrize("override, message", [
    ("study.timeseries_seconds=-1", "study.timeseries_seconds = -1.0 must be a finite number > 0 [s]"),
    ("study.timeseries_seconds=nan", "study.timeseries_seconds = nan must be a finite number > 0 [s]"),
    ("study.timeseries_rate=1e9", "study.timeseries_seconds = 4 s at study.timeseries_rate = 1e+09 Hz is 4e+09 "
                                  "samples; at most 10,000,000"),
    ("study.timeseries_seconds=1e7", "study.timeseries_seconds = 1e+07 s is longer than the 604800 s"),
    ("study.seed=-1", "study.seed = -1 must be >= 0"),
    ("study.monte_carlo_samples=1000000000", "study.monte_carlo_samples = 1000000000 must lie in [1, 1,000,000]"),
    ("study.monte_carlo_samples=0", "study.monte_carlo_samples = 0 must lie in [1, 1,000,000]"),
    (f"duty_cycle.phases=[{{{PHASE}, duration=3e11}}]", "the phases add up to 3e+11 s (8.333e+07 h) of operation a "
                                                        "day (duration x repeats); a day has 86400 s"),
    (f"duty_cycle.phases=[{{{PHASE}, duration=1, repeats=1000000000}}]",
     "repeats = 1000000000 must be a whole number >= 1 and <= 1000"),
    ("mixer.m=1e308", "parameter 'm': value 1e+308 is out of range; expected a number in kg, >= 0 and <= 4.4e+09"),
])
def test_sizes_and_values_are_refused_before_anything_is_written(project, override, message):
    """Each of these ended in a memory traceback, an endless run or an error mid-run after writing config.toml."""
    out = project / "run"
    code, lines = cli(*pipeline_args(project, out, override, "study.method=\"transient\""))
    assert code == 2 and len(lines) == 1, lines
    assert message in lines[0], lines[0]
    assert not out.exists()


@pytest.mark.parametrize("args, message", [
    (["--duration", "1e6"], "duration = 1e+06 s is longer than the 604800 s (7 days)"),
    (["--duration", "86400", "--rate", "1000"], "duration = 86400 s at rate = 1000 Hz is 8.64e+07 samples; "
                                                "at most 10,000,000"),
])
def test_simulate_size_is_bounded_before_allocating(tmp_path, args, message):
    out = tmp_path / "x.parquet"
    code, lines = cli("simulate", *args, "--out", out)
    assert code == 2 and len(lines) == 1 and message in lines[0], lines
    assert not out.exists()


@pytest.mark.parametrize("args, message", [
    (["simulate", "--model", "wrong", "--out", "x.parquet"], "Invalid value for '--model': 'wrong' is not one of"),
    (["simulate"], "Missing option '--out'. (see '"),
    (["nope"], "No such command 'nope'."),
    (["--bogus"], "No such option '--bogus'"),
    (["pipeline", "run", "--jobs", "0"], "Invalid value for '--jobs'"),
    (["wear", "--samples", "0", "--out", "w"], "Invalid value for '--samples'"),
])
def test_click_usage_errors_are_one_line(args, message):
    """Click prints usage, a hint, a blank line and the error: four lines; feedmix prints one."""
    res = subprocess.run([sys.executable, "-m", "feedmix.cli", *args], capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("feedmix: error: ") and message in lines[0], res.stderr
    assert not res.stdout


# ------------------------------------------------------- commands that write into a run folder

def test_commands_writing_into_a_run_folder_take_the_lock(done, tmp_path):
    """`feedmix wear` overwrote wear_summary.json while a pipeline run used the folder; now each waits its turn."""
    project, out, _ = done
    log = out / "datasets" / "logs" / "log=field_log_synthetic" / "part-0.parquet"
    before = snapshot(out)
    with RunLock(out):  # a pipeline run holds the folder
        for args in (["wear", "--config", project / "pipelines" / "default.toml", "--out", out],
                     ["report", "--out", out],
                     ["ingest", project / "data" / "field_log_synthetic.csv", "--out", out],
                     ["fuse", log, "--design", "baseline", "--out", out]):
            code, lines = cli(*args)
            assert code == 2 and len(lines) == 1, (args, lines)
            assert "another feedmix run is using this folder" in lines[0], lines
    after = snapshot(out)
    after[".feedmix/run.lock"] = before[".feedmix/run.lock"]  # the holder's note in the lock file
    assert after == before
    # a folder that is not a run folder is a plain output folder: no lock, no .feedmix/ in it
    code, lines = cli("ingest", project / "data" / "field_log_synthetic.csv", "--out", tmp_path / "plain")
    assert code == 0, lines
    assert not (tmp_path / "plain" / ".feedmix").exists()


@pytest.mark.slow
def test_report_command_replaces_only_its_own_figures(done):
    project, out, _ = done
    (out / "figures" / "my_plot.png").write_bytes(b"\x89PNG mine")
    (out / "figures" / "old_feedmix_figure.png").write_bytes(b"\x89PNG feedmix's")
    man = Manifest.load(out)
    man.files.add("figures/old_feedmix_figure.png")  # as a figure of an earlier report
    man.save()
    code, lines = cli("report", "--out", out)
    assert code == 0, lines
    assert (out / "figures" / "my_plot.png").read_bytes() == b"\x89PNG mine"
    assert not (out / "figures" / "old_feedmix_figure.png").exists()
    assert (out / "figures" / "tornado.png").is_file()
    # the report's record follows the rebuilt files: the next run finds it up to date
    assert {name: what for name, what, _ in quick(project, out).stages}["report"] == "up to date"


@pytest.mark.slow
def test_report_refuses_a_folder_mixing_definitions(done):
    """A run killed after some stages of a changed definition left wear at the new k_a, gain at the old."""
    project, out, _ = done
    quick(project, out, "wear.k_a=2e-4", only=("wear",))  # the state such a killed run leaves
    code, lines = cli("report", "--out", out)
    assert code == 2 and len(lines) == 1, lines
    assert "its outputs come from different definitions: stage gain ran with wear.k_a = 0.0001, stage wear " \
           "with 0.0002" in lines[0], lines
    quick(project, out, "wear.k_a=2e-4")  # the promise: a run brings them in line, and the report is built
    code, lines = cli("report", "--out", out)
    assert code == 0, lines


@pytest.mark.slow
def test_dropped_logs_leave_no_outputs_behind(done):
    project, out, _ = done
    assert (out / "datasets" / "logs").is_dir() and LockFile(out).get("fuse")
    quick(project, out, "sensors.logs=[]")
    for rel in ("datasets/logs", "datasets/fusion", "ingest", "fusion"):
        assert not (out / rel).exists(), rel
    lock = LockFile(out)
    assert lock.get("ingest") is None and lock.get("fuse") is None
    assert "This run has no field logs" in (out / "report.md").read_text()
    assert not definition_conflicts(lock.stages)


# ---------------------------------------------------------------------- reproducible folders

def test_cache_does_not_depend_on_the_working_folder_or_the_project_location(done, tmp_path_factory, monkeypatch):
    project, out, _ = done
    elsewhere = tmp_path_factory.mktemp("elsewhere")
    monkeypatch.chdir(elsewhere)  # the attack: the same definition run from another folder
    code, lines = cli("pipeline", "status", "--config", project / "pipelines" / "default.toml", "--out", out,
                      *sum((["-S", s] for s in SMALL), []))
    assert code == 0 and all("up to date" in line or "skipped: no [fleet]" in line for line in lines[1:]), lines
    assert sum("up to date" in line for line in lines) == len(STAGE_NAMES) - 2, lines  # all but the fleet's
    moved = tmp_path_factory.mktemp("moved") / "project"
    shutil.move(project, moved)  # and the whole project moved
    code, lines = cli("pipeline", "status", "--config", moved / "pipelines" / "default.toml", "--out",
                      moved / "run", *sum((["-S", s] for s in SMALL), []))
    assert code == 0 and all("up to date" in line or "skipped: no [fleet]" in line for line in lines[1:]), lines
    assert sum("up to date" in line for line in lines) == len(STAGE_NAMES) - 2, lines  # all but the fleet's


def test_status_exit_code_and_missing_sensors(done):
    project, out, _ = done
    base = ["pipeline", "status", "--config", project / "pipelines" / "default.toml", "--out", out,
            *sum((["-S", s] for s in SMALL), [])]
    assert cli(*base)[0] == 0
    code, lines = cli(*base, "-S", "study.seed=5")
    assert code == 1 and "  gain       out of date: parameter study.seed 1 -> 5" in lines
    for command in ("status", "run"):
        args = [command if a == "status" else a for a in base]
        code, lines = cli(*args, "--sensors", project / "missing.csv")
        assert code == 2 and lines == [f"feedmix: error: --sensors {project / 'missing.csv'}: file not found"]


@pytest.mark.slow
def test_run_folder_definition_reproduces_the_run(project, tmp_path, monkeypatch):
    """config.toml was a copy of the variant: base not merged, its relative paths broken from the run folder."""
    sub = project / "pipelines" / "variants"
    sub.mkdir()
    (sub / "v.toml").write_text('[pipeline]\nbase = "../calibration-example.toml"\n[wear]\nk_a = 2e-4\n')
    log = tmp_path / "extra_log.csv"
    shutil.copyfile(project / "data" / "field_log_synthetic.csv", log)
    out1 = project / "run1"
    # the base's ../data/tread_depths_example.csv is relative to pipelines/, not to pipelines/variants/
    small = [s for s in SMALL if not s.startswith("calibration.")]  # the base names the tread file itself
    r1 = run(sub / "v.toml", out1, [*small, "study.seed=7"], [log], jobs=1, verbosity=-1)
    assert {what for name, what, _ in r1.stages if not name.startswith("fleet")} == {"ran"}
    text = (out1 / "config.toml").read_text()
    assert "base =" not in text and "k_a = 0.0002" in text and "seed = 7" in text
    elsewhere = tmp_path / "cwd"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    out2 = tmp_path / "run2"
    run(out1 / "config.toml", out2, jobs=1, verbosity=-1)  # nothing but the run folder's definition
    a, b = LockFile(out1), LockFile(out2)
    assert set(a.stages) == set(b.stages) == {"simulate", "wear", "gain", "contact", "ingest", "fuse", "report"}
    paths = {f"{table}.{key}" for table, key in PATH_KEYS}  # spelled from another folder: compared by content
    for name in a.stages:
        pa, pb = ({k: v for k, v in r.get(name)["params"].items() if k not in paths} for r in (a, b))
        assert pa == pb, name
        assert sorted(a.get(name)["files"].values()) == sorted(b.get(name)["files"].values()), name
    import pandas as pd

    for name in ("tyres", "gain", "slip", "logs", "fusion"):
        pd.testing.assert_frame_equal(pd.read_parquet(out1 / "datasets" / name),
                                      pd.read_parquet(out2 / "datasets" / name), obj=name)


def test_definition_toml_round_trips():
    import tomllib

    from feedmix.config import dump_toml, read_with_base

    for f in sorted((ROOT / "pipelines").glob("*.toml")):
        raw = read_with_base(f)
        assert tomllib.loads(dump_toml(raw)) == raw, f
    hostile = {"duty_cycle": {"name": 'x"\n\\ ]] [[ \x7f\x00 é', "phases": [{"name": "a b", "f": 0.5}]},
               "designs": {"with.dot": {"windings": [{"mass_share": 1.0, "radius": 1e-300}]}},
               "study": {"seed": 2**62, "timeseries_rate": float("inf")}, "sensors": {"logs": []}}
    assert tomllib.loads(dump_toml(hostile)) == hostile


def test_every_bundled_definition_validates_by_name(tmp_path, monkeypatch):
    """`--config NAME` from any folder: a variant's base and data are found also when the bundled folder is a
    link (as in a source checkout), where its relative paths were once re-expressed from the link."""
    from feedmix.config import bundled_definitions, find_definition, load_config

    monkeypatch.chdir(tmp_path)
    names = list(bundled_definitions())
    assert {"default", "sine", "tyre", "coupled", "fleet-example", "calibration-example"} <= set(names)
    for name in names:
        load_config(find_definition(name))


# ------------------------------------------------------------------------------------- messages

def test_ingest_stage_error_keeps_line_column_and_path(project, tmp_path):
    odd = tmp_path / "odd: dir"  # a ': ' in the path was taken for the end of the file name
    odd.mkdir()
    rows = (project / "data" / "field_log_synthetic.csv").read_text().splitlines()[:3000]
    rows[49] = "0.49,abc,1,2"  # line 50
    bad = odd / "bad.csv"
    bad.write_text("\n".join(rows) + "\n")
    good = odd / "good.csv"
    shutil.copyfile(project / "data" / "field_log_synthetic.csv", good)
    out = project / "run"
    code, lines = cli(*pipeline_args(project, out, "sensors.logs=[]"), "--jobs", "2", "--sensors", good,
                      "--sensors", bad)  # two logs on two workers: the error travels back from one
    assert code == 2
    assert lines == [f"feedmix: error: {bad}, line 50, column 'Acceleration x (m/s^2)': not a number: 'abc'"]


def test_fuse_errors_name_the_file(project, tmp_path):
    short = tmp_path / "short.csv"
    short.write_text("\n".join((project / "data" / "field_log_synthetic.csv").read_text().splitlines()[:300]) + "\n")
    out = project / "run"
    code, lines = cli(*pipeline_args(project, out, "sensors.logs=[]"), "--sensors", short)
    assert code == 2 and lines == [f"feedmix: error: {short}: the log has 299 samples; the filter needs at least 500"]
    code, lines = cli("ingest", short, "--out", tmp_path / "logs")
    assert code == 0, lines
    parquet = tmp_path / "logs" / "short.parquet"
    code, lines = cli("fuse", parquet, "--design", "baseline", "--out", tmp_path / "fused")
    assert code == 2 and lines == [f"feedmix: error: {parquet}: the log has 299 samples; the filter needs at least "
                                   "500"]


def test_override_errors_are_blamed_on_the_override(project):
    cfg = project / "pipelines" / "default.toml"
    code, lines = cli("pipeline", "status", "--config", cfg, "-S", "study.timeseries_seconds=4.0", "-S",
                      "study.seed=-1")
    assert code == 2 and lines == ["feedmix: error: -S 'study.seed=-1': study.seed = -1 must be >= 0 (a NumPy random "
                                   "seed)"]
    # a value wrong in the file is still the file's
    bad = project / "pipelines" / "bad.toml"
    bad.write_text('[pipeline]\nbase = "default.toml"\n[study]\nseed = -1\n')
    code, lines = cli("pipeline", "status", "--config", bad, "-S", "study.timeseries_seconds=4.0")
    assert code == 2 and lines == [f"feedmix: error: {bad}: study.seed = -1 must be >= 0 (a NumPy random seed)"]


@pytest.mark.slow
def test_ingest_and_fuse_replace_only_their_own_files(project, tmp_path):
    """`feedmix ingest/fuse --out DIR` replaced a user's file of the output's name; now they refuse, writing nothing."""
    csv = project / "data" / "field_log_synthetic.csv"
    logs, fused = tmp_path / "logs", tmp_path / "fused"
    logs.mkdir()
    fused.mkdir()
    (logs / "field_log_synthetic.parquet").write_bytes(b"my own parquet")
    (fused / "fusion.json").write_text('{"mine": true}')
    code, lines = cli("ingest", csv, "--out", logs)
    assert code == 2 and lines[0] == (f"feedmix: error: {logs / 'field_log_synthetic.parquet'}: exists and was not "
                                      "written by feedmix; feedmix does not replace your files: move it away or give "
                                      "another --out")
    assert sorted(p.name for p in logs.iterdir()) == ["field_log_synthetic.parquet"]
    assert (logs / "field_log_synthetic.parquet").read_bytes() == b"my own parquet"
    # a link of the user's is not replaced either; feedmix's own outputs are (a second run)
    (logs / "field_log_synthetic.parquet").unlink()
    (logs / "field_log_synthetic.ingest.json").symlink_to(tmp_path / "elsewhere.json")
    code, lines = cli("ingest", csv, "--out", logs)
    assert code == 2 and "field_log_synthetic.ingest.json: exists and was not written by feedmix" in lines[0]
    (logs / "field_log_synthetic.ingest.json").unlink()
    for _ in range(2):
        code, lines = cli("ingest", csv, "--out", logs)
        assert code == 0, lines
    parquet = logs / "field_log_synthetic.parquet"
    code, lines = cli("fuse", parquet, "--design", "baseline", "--sensor-height", "0.5", "--out", fused)
    assert code == 2 and lines[0].startswith(f"feedmix: error: {fused / 'fusion.json'}: exists and was not written")
    assert sorted(p.name for p in fused.iterdir()) == ["fusion.json"] and json.loads((fused / "fusion.json")
                                                                                    .read_text()) == {"mine": True}
    (fused / "fusion.json").unlink()
    for _ in range(2):
        code, lines = cli("fuse", parquet, "--design", "baseline", "--sensor-height", "0.5", "--out", fused)
        assert code == 0, lines
