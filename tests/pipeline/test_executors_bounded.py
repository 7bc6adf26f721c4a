"""Executors that cannot hang or swamp the machine (issue 26): attack, then promise.

``--jobs 1000`` started 1000 processes for 20 samples; a ``--scheduler`` port that accepts and never answers
held a run past 400 s although a 10 s timeout was passed; one that answers garbage ended in a 3 EiB
allocation traceback; ``bogus``, ``http://...``, ``tcp://[::1`` were ValueErrors, ``''`` silently ran locally.
"""

import socket
import threading
import time

import pytest

from feedmix.pipeline.executors import NETWORK_TIMEOUT, ExecutorError, LocalExecutor, _cores, make_executor


def _square(x):
    return x * x


def test_jobs_are_capped_by_the_cores_and_the_work():
    with LocalExecutor(1000) as pool:
        assert pool.jobs == _cores()
        assert list(pool.map(_square, range(3))) == [0, 1, 4]
        assert pool._size <= min(3, _cores())  # at most one worker per item
        assert list(pool.map(_square, range(40))) == [x * x for x in range(40)]
        assert pool._size <= _cores()


@pytest.mark.parametrize("address, message", [
    ("", "--scheduler '': give the scheduler's address"),
    ("  ", "give the scheduler's address"),
    ("bogus", "--scheduler 'bogus': needs a host and a port"),
    ("http://host:8787", "speaks tcp:// or tls://, not http://"),
    ("tcp://[::1", "--scheduler 'tcp://[::1': not an address"),
    ("tcp://host:99999", "not an address"),
    ("tcp://:8786", "needs a host and a port"),
])
def test_scheduler_addresses_are_checked_before_anything_runs(address, message):
    pytest.importorskip("distributed")
    with pytest.raises(ExecutorError, match=message.replace("[", r"\[").replace("(", r"\(")):
        make_executor("dask", None, address)


def test_a_scheduler_for_the_local_executor_is_refused_even_when_empty():
    with pytest.raises(ExecutorError, match="--scheduler is for --executor dask"):
        make_executor("local", None, "")


@pytest.fixture
def port_that(request):
    """A port on 127.0.0.1 that accepts connections and then stays silent or answers garbage."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(8)
    held = []

    def serve():
        while True:
            try:
                conn, _ = server.accept()
            except OSError:
                return
            held.append(conn)
            if request.param == "garbage":
                conn.sendall(b"\xff" * 64 + b"HTTP/1.1 200 OK\r\n\r\n" * 8)

    threading.Thread(target=serve, daemon=True).start()
    yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    server.close()
    for c in held:
        c.close()


@pytest.mark.slow
@pytest.mark.parametrize("port_that", ["silent", "garbage"], indirect=True)
def test_a_scheduler_that_does_not_answer_fails_within_the_timeout(port_that):
    pytest.importorskip("distributed")
    t0 = time.monotonic()
    with pytest.raises(ExecutorError, match=r"cannot reach the Dask scheduler 'tcp://127\.0\.0\.1:\d+': it did not answer"):
        with make_executor("dask", None, port_that) as pool:
            list(pool.map(_square, [1, 2]))
    # connect and the wait for workers, each NETWORK_TIMEOUT, plus 5 s of slack for a loaded machine
    assert time.monotonic() - t0 < 2 * NETWORK_TIMEOUT + 10


@pytest.mark.slow
def test_a_scheduler_without_workers_says_so():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=0, dashboard_address=None, silence_logs=40) as cluster:
        with pytest.raises(ExecutorError, match="has no workers.*start workers with `dask worker ADDRESS`"):
            with make_executor("dask", None, cluster.scheduler_address) as pool:
                list(pool.map(_square, [1, 2]))
