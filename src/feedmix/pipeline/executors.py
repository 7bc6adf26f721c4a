"""Where the pipeline's parallel work runs: a local process pool, or a Dask cluster.

An executor maps a module-level function over a list of picklable items and
yields the results in order (``executor.map(function, items)``).  The
Monte Carlo hands it its chunks, the ingest and fuse stages one task per
field log.  Results do not depend on the executor: the items carry every
input (seeded samples, file paths), and the results come back in order.

``local``
    :class:`concurrent.futures.ProcessPoolExecutor` with ``jobs`` workers
    (all cores when omitted), started on first use; ``jobs = 1`` runs in
    this process.  The pool never has more workers than the machine has
    cores or the work has items (``--jobs 1000`` for 20 samples starts at
    most 20, and no more than the cores).  Its workers die with the process that started them and
    never hold the run lock (:func:`_worker_init`): a run killed with
    SIGKILL or SIGTERM leaves no worker behind to block the next run.
``dask``
    A ``dask.distributed`` cluster: a :class:`~distributed.LocalCluster` of
    ``jobs`` single-threaded worker processes (2 when omitted), or the
    scheduler at ``scheduler`` (``tcp://host:8786``, checked before anything
    is written: :func:`scheduler_address`).  Every wait on the network is
    bounded by :data:`NETWORK_TIMEOUT`: a port that accepts and never
    answers, one that answers garbage and a scheduler without workers are
    each one line (:class:`ExecutorError`).  Tasks of a worker that
    dies are re-run elsewhere by Dask (``distributed.scheduler.allowed-failures``,
    3 by default); a task that raises is retried ``retries`` times.  Workers
    write their Parquet partitions straight into the run folder's staging
    area, so on a real cluster the run folder must be on a file system
    all workers share (and feedmix must be installed on every worker).

Dask is optional: ``pip install 'feedmix[dask]'``.
"""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor

from ..errors import FeedmixError
from . import store

EXECUTORS = ("local", "dask")


class ExecutorError(FeedmixError, RuntimeError):
    """The requested executor cannot be used (e.g. Dask is not installed, or its scheduler is unreachable)."""


#: Longest wait for the Dask scheduler [s]: to connect, for its answer, for its first worker.
NETWORK_TIMEOUT = 10.0

#: How often a pool worker checks that the process that started it is alive [s].
WATCH_INTERVAL = 0.25
_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def _parent_alive(parent_pid: int) -> bool:
    """Whether the process that started this worker still runs."""
    if os.name == "nt":  # Windows does not re-parent orphans: ask the parent's process handle
        parent = multiprocessing.parent_process()
        return parent is None or parent.is_alive()
    return os.getppid() == parent_pid  # an orphan is re-parented (to init or a subreaper)


def _watch_parent(parent_pid: int) -> None:
    while _parent_alive(parent_pid):
        time.sleep(WATCH_INTERVAL)
    os._exit(1)  # no clean-up: the parent is gone, and the next run's recover() removes the staging folder


def _worker_init(parent_pid: int, lock_files) -> None:
    """First thing every local pool worker runs: drop the run lock, then die with the parent.

    * A forked worker inherits the parent's descriptor of ``DIR/.feedmix/run.lock``,
      and an ``flock`` lives as long as any descriptor of it: the worker points
      that descriptor at ``/dev/null`` (``dup2``, so the number stays valid for the
      inherited file object), after checking it is that file (device and inode).
    * On Linux ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` has the kernel kill the worker
      when its parent dies; everywhere a daemon thread checks every
      :data:`WATCH_INTERVAL` seconds that the parent is alive and exits otherwise
      (a worker blocked on its task queue would wait forever: it holds the queue's
      write end itself).
    """
    if lock_files:
        null = os.open(os.devnull, os.O_RDWR)
        for fd, dev, ino in lock_files:
            with contextlib.suppress(OSError):
                st = os.fstat(fd)
                if (st.st_dev, st.st_ino) == (dev, ino):
                    os.dup2(null, fd)
        os.close(null)
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    if not _parent_alive(parent_pid):  # the parent died before the death signal was armed
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent_pid,), name="feedmix-parent-watch", daemon=True).start()


class LocalExecutor:
    """A process pool on this machine (or this process, with one job).

    The pool uses the platform's default start method (``fork`` on Linux: the
    workers share the already imported and compiled code, where ``spawn``
    would import feedmix again in each, about 2 s); :func:`_worker_init` makes
    the workers safe whichever method it is.
    """

    name = "local"

    def __init__(self, jobs: int | None = None):
        self.jobs = min(jobs or _cores(), _cores())  # more workers than cores only compete for them
        self._pool = None
        self._size = 0

    def map(self, function, items):
        items = list(items)
        want = min(self.jobs, len(items))  # no idle workers: at most one per item
        if want <= 1:
            return map(function, items)
        if self._pool is not None and self._size < want:  # a bigger map than the first: a bigger pool
            self.close()
        if self._pool is None:
            self._pool = ProcessPoolExecutor(max_workers=want, initializer=_worker_init,
                                             initargs=(os.getpid(), store.held_lock_files()))
            self._size = want
        return self._pool.map(function, items)

    def close(self, abort: bool = False):
        """Shut the pool down; ``abort`` (on an error) drops queued tasks and stops running ones."""
        if self._pool is None:
            return
        pool, self._pool = self._pool, None
        if abort:
            # the pool's own list of its worker processes; there is no public way to stop running tasks
            procs = list((getattr(pool, "_processes", None) or {}).values())
            pool.shutdown(wait=False, cancel_futures=True)
            for p in procs:
                with contextlib.suppress(Exception):
                    p.terminate()
            for p in procs:
                with contextlib.suppress(Exception):
                    p.join(5)
        else:
            pool.shutdown()

    def __enter__(self):
        return self

    def __exit__(self, exc_type, *exc):
        self.close(abort=exc_type is not None)


def _cores() -> int:
    """The cores this process may use (its CPU affinity where the platform tells it)."""
    with contextlib.suppress(AttributeError, OSError):
        return max(1, len(os.sched_getaffinity(0)))
    return os.cpu_count() or 1


def scheduler_address(address: str) -> str:
    """``address`` once it reads as a Dask scheduler's (``tcp://host:port``, ``tls://...``, ``host:port``).

    Raises :class:`ExecutorError` (one line) for an empty address, another protocol
    (``http://`` is the dashboard's) or an address that does not parse (``tcp://[::1``).
    """
    from urllib.parse import urlsplit

    text = address.strip()
    if not text:
        raise ExecutorError("--scheduler '': give the scheduler's address, e.g. tcp://host:8786 (or leave "
                            "--scheduler out for a local cluster)")
    url = text if "://" in text else f"tcp://{text}"
    scheme = url.split("://", 1)[0].lower()
    if scheme not in ("tcp", "tls", "inproc", "ucx", "ws", "wss"):
        raise ExecutorError(f"--scheduler {address!r}: a Dask scheduler speaks tcp:// or tls://, not {scheme}:// "
                            "(http:// is its dashboard's address); e.g. tcp://host:8786")
    try:
        parts = urlsplit(url)
        port = parts.port
        host = parts.hostname
    except ValueError as exc:
        raise ExecutorError(f"--scheduler {address!r}: not an address ({exc}); e.g. tcp://host:8786") from None
    if scheme in ("tcp", "tls") and (not host or port is None):
        raise ExecutorError(f"--scheduler {address!r}: needs a host and a port, e.g. tcp://host:8786")
    return url


class DaskExecutor:
    """A Dask cluster: a LocalCluster, or the scheduler at an address."""

    name = "dask"

    def __init__(self, jobs: int | None = None, scheduler: str | None = None, retries: int = 2):
        try:
            import dask.distributed  # noqa: F401
        except ImportError:
            raise ExecutorError("--executor dask needs Dask, which is not installed: pip install 'feedmix[dask]'") \
                from None
        self.jobs, self.retries = jobs, retries
        self.scheduler = scheduler_address(scheduler) if scheduler is not None else None
        self.cluster = self.client = None

    def _connect(self):
        """Start the LocalCluster or connect to the scheduler, on first use (so a cached run starts none)."""
        import dask
        from dask.distributed import Client, LocalCluster

        wait = f"{NETWORK_TIMEOUT:g}s"
        if not self.scheduler:
            self.cluster = LocalCluster(n_workers=min(self.jobs or 2, _cores()), threads_per_worker=1,
                                        processes=True, dashboard_address=None, silence_logs=40)
            self.client = Client(self.cluster)
            return
        done, failure = threading.Event(), []

        def connect():
            try:
                with dask.config.set({"distributed.comm.timeouts.connect": wait}):
                    self.client = Client(self.scheduler, timeout=wait)
                    self.client.wait_for_workers(1, timeout=NETWORK_TIMEOUT)
            except BaseException as exc:  # noqa: BLE001 - handed to the waiting thread
                failure.append(exc)
            finally:
                done.set()

        # Client's own timeout does not bound the handshake (a port that accepts and never answers held the
        # run for minutes): the connection is made in a thread given 2 x NETWORK_TIMEOUT, connect and workers
        t0 = time.monotonic()
        threading.Thread(target=connect, name="feedmix-dask-connect", daemon=True).start()
        if not done.wait(2 * NETWORK_TIMEOUT + 5):
            failure.append(TimeoutError("no answer"))
        try:
            if failure:
                raise failure[0]
        except Exception as exc:  # noqa: BLE001 - whatever the far end did (silence, garbage, no workers): one line
            self.close()
            what = ("has no workers" if "workers" in str(exc).lower() else
                    "did not answer" if isinstance(exc, (TimeoutError, OSError)) else "did not answer as a Dask "
                    "scheduler")
            raise ExecutorError(f"cannot reach the Dask scheduler {self.scheduler!r}: it {what} within "
                                f"{time.monotonic() - t0:.0f} s "
                                f"({type(exc).__name__}: {' '.join(str(exc).split())[:200]})"
                                + ("; start workers with `dask worker ADDRESS`" if what == "has no workers" else "")
                                ) from None

    def map(self, function, items):
        if self.client is None:
            self._connect()
        futures = self.client.map(function, list(items), pure=False, retries=self.retries)
        for fut in futures:
            yield fut.result()

    def close(self):
        client, cluster, self.client, self.cluster = self.client, self.cluster, None, None
        if client is not None:
            with contextlib.suppress(Exception):
                client.close(timeout=NETWORK_TIMEOUT)
        if cluster is not None:
            cluster.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def make_executor(kind: str = "local", jobs: int | None = None, scheduler: str | None = None):
    """The executor of the given kind (see the module docstring)."""
    if kind == "local":
        if scheduler is not None:
            raise ExecutorError("--scheduler is for --executor dask")
        return LocalExecutor(jobs)
    if kind == "dask":
        return DaskExecutor(jobs, scheduler)
    raise ExecutorError(f"unknown executor {kind!r}; known executors: {', '.join(EXECUTORS)}")
