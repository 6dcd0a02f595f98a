"""Faults on a real Dask cluster on loopback and on local worker processes: each reported in one line (exit 2, no
traceback) that says what was lost, that the store is intact and how to --resume; wrong addresses refused whatever
answers on them; pool workers that end with their client; the store's write-ahead log kept bounded."""

import json
import os
import signal
import socket
import sqlite3
import subprocess
import sys
import threading
import time
from contextlib import contextmanager

import numpy as np
import pytest

from helpers import slow_env
from suv_mj.cli import app as cli
from suv_mj.studies import cluster, doe, sizes, store as store_mod
from suv_mj.studies.store import Store, design_hashes

psutil = pytest.importorskip("psutil")  # distributed's own dependency


CLUSTERS = """
import json, os, sys, time
from distributed.cli import dask_scheduler, dask_worker  # imported once: each process below is forked from here

def fork(command, argv):
    pid = os.fork()
    if pid == 0:
        try:
            command.main(argv)
        finally:
            os._exit(0)
    return pid

folder, sizes = sys.argv[1], json.loads(sys.argv[2])
files = {name: os.path.join(folder, f"{name}.json") for name in sizes}
pids = {name: [fork(dask_scheduler, ["--host", "127.0.0.1", "--port", "0", "--dashboard-address", ":0",
                                     "--scheduler-file", files[name]])] for name in sizes}
out = {}
for name, workers in sizes.items():
    while not (os.path.exists(files[name]) and open(files[name]).read().strip()):
        time.sleep(0.05)
    address = json.load(open(files[name]))["address"]
    pids[name] += [fork(dask_worker, [address, "--nthreads", "1", "--no-nanny", "--no-dashboard",
                                      "--host", "127.0.0.1"]) for _ in range(workers)]
    out[name] = [address, pids[name]]
print(json.dumps(out), flush=True)
for pid in sum(pids.values(), []):
    os.waitpid(pid, 0)
"""


@pytest.fixture(scope="module")
def clusters(tmp_path_factory):
    """Dask clusters on 127.0.0.1, one per test that needs one: ``{name: (address, scheduler process, worker
    processes)}``; ``workers`` and ``scheduler`` have two single-threaded workers each (no nanny: a killed worker
    stays dead), ``none`` has none.

    Every scheduler and worker is a process of its own, killed alone; all are forked from one process that
    imported distributed once (an import costs about a second of CPU per process)."""
    sizes = {"workers": 2, "scheduler": 2, "none": 0}
    folder = tmp_path_factory.mktemp("clusters")
    log = open(folder / "clusters.log", "w")
    # the Dask workers are forked from the launcher: the chunks they evaluate sleep as the scheduler tests' studies
    launcher = subprocess.Popen([sys.executable, "-c", CLUSTERS, str(folder), json.dumps(sizes)], env=slow_env(0.25),
                                stdout=subprocess.PIPE, stderr=log, text=True, start_new_session=True)
    try:
        answer = []
        ready = threading.Thread(target=lambda: answer.append(launcher.stdout.readline()), daemon=True)
        ready.start()
        ready.join(60)
        assert answer and answer[0], "the schedulers did not start"
        out = {}
        for name, (address, pids) in json.loads(answer[0]).items():
            procs = [psutil.Process(pid) for pid in pids]
            out[name] = (address, procs[0], procs[1:])
        from distributed import Client

        for name, workers in sizes.items():
            if workers:
                with Client(out[name][0], timeout="30s", set_as_default=False) as c:
                    c.wait_for_workers(workers, timeout=60)
        yield out
    finally:
        os.killpg(launcher.pid, signal.SIGKILL)  # the launcher and every process forked from it
        launcher.communicate()
        log.close()


def _rows(path) -> int:
    if not path.exists():
        return 0
    db = sqlite3.connect(path, timeout=5)
    try:
        return db.execute("SELECT COUNT(*) FROM results").fetchone()[0]
    except sqlite3.OperationalError:
        return 0
    finally:
        db.close()


def _study(argv, delay: float):
    return subprocess.Popen([sys.executable, "-m", "suv_mj.cli", "study", *argv], env=slow_env(delay),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for_rows(path, proc, n: int) -> None:
    deadline = time.monotonic() + 120
    while _rows(path) < n:
        assert proc.poll() is None, f"the study ended before the fault: {proc.communicate()[1][-2000:]}"
        assert time.monotonic() < deadline, "the study stored nothing"
        time.sleep(0.1)


def _one_error_line(err: str) -> str:
    """The one error line of a study that ended on a fault (progress bars aside), with no traceback."""
    assert "Traceback" not in err, err[-3000:]
    lines = [line for line in err.replace("\r", "\n").splitlines() if line.startswith("suv-mj: error:")]
    assert len(lines) == 1, err[-3000:]
    others = [line for line in err.replace("\r", "\n").splitlines()
              if line.strip() and not line.startswith("suv-mj: error:") and "design/s" not in line
              and not line.lstrip().startswith("doe:")]
    assert not others, others
    return lines[0]


# ------------------------------------------------------------------------------------------ losses mid-study
@pytest.fixture(scope="module")
def uninterrupted(model):
    return doe.run(model, progress=False).factorial_db


@pytest.mark.parametrize("lose", ["workers", "scheduler"])
def test_a_lost_cluster_ends_in_one_line_and_the_study_resumes(tmp_path, uninterrupted, clusters, lose):
    out, store = tmp_path / "doe", tmp_path / ".doe.store" / "store.sqlite"
    address, scheduler, workers = clusters[lose]
    proc = _study(["doe", "--scheduler", address, "--out", str(out)], delay=0.25)
    _wait_for_rows(store, proc, 2)
    for p in (workers if lose == "workers" else [scheduler]):
        p.kill()
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 2, err[-3000:]
    line = _one_error_line(err)
    assert ("lost every worker" if lose == "workers" else "lost the scheduler") in line
    assert "the store is intact" in line and f"--out {out} --resume" in line
    kept = _rows(store)
    assert kept >= 2 and not out.exists()
    assert cli.main(["study", "doe", "--out", str(out), "--resume"]) == 0  # the store as it was: nothing lost
    resumed = json.loads((out / "doe.json").read_text())
    assert resumed["evaluations"]["cached"] == kept
    y = np.loadtxt(out / "doe_factorial.csv", delimiter=",", skiprows=1, usecols=-1)
    np.testing.assert_allclose(y, uninterrupted, rtol=0, atol=1e-6)  # the CSV's 9 digits


def test_a_dead_local_worker_ends_in_one_line(tmp_path, monkeypatch):
    if sizes.available_cpus() < 2:
        pytest.skip("a pool of two workers needs two CPUs")
    out, store = tmp_path / "doe", tmp_path / ".doe.store" / "store.sqlite"
    proc = _study(["doe", "--workers", "2", "--out", str(out)], delay=0.3)
    _wait_for_rows(store, proc, 2)
    kids = [k for k in psutil.Process(proc.pid).children() if "spawn_main" in " ".join(k.cmdline())]
    kids[0].kill()
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 2
    line = _one_error_line(err)
    assert "--workers 2: a worker process died" in line and "the store is intact" in line and "--resume" in line


# ------------------------------------------------------------------------------------------ wrong addresses
@contextmanager
def _server(answer):
    """The port of a TCP server on loopback: ``answer`` bytes are sent to each connection, ``"silent"`` says nothing
    (as an HTTP port, a dashboard's say), ``"close"`` closes each at once; ``"none"``: a port nothing listens on."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    port = srv.getsockname()[1]
    if answer == "none":
        srv.close()
        yield port
        return
    srv.listen()
    stop, held = threading.Event(), []

    def serve():
        srv.settimeout(0.2)
        while not stop.is_set():
            try:
                conn, _ = srv.accept()
            except OSError:
                continue
            if answer == "close":
                conn.close()
                continue
            if answer != "silent":
                conn.sendall(answer)
            held.append(conn)

    t = threading.Thread(target=serve, daemon=True)
    t.start()
    try:
        yield port
    finally:
        stop.set()
        t.join()
        for c in held:
            c.close()
        srv.close()


@pytest.mark.parametrize("answer,scheme,needle", [
    ("silent", "tcp", "sends no Dask handshake within 0.5 s"),
    (b"HTTP/1.1 400 Bad Request\r\n\r\n", "tcp", "answers, but not as a Dask scheduler (its answer begins 'HTTP/1.1"),
    (b"SSH-2.0-OpenSSH_9.6\r\n", "tcp", "answers, but not as a Dask scheduler"),
    ("close", "tcp", "without a Dask handshake"),
    ("none", "tcp", "nothing listens"),
    ("silent", "tls", "tls:// scheme is not supported"),
    ("silent", "ucx", "ucx:// scheme is not supported"),
    ("silent", "http", "http:// scheme is not supported"),
])
def test_a_wrong_address_is_refused_whatever_answers(tmp_path, capsys, monkeypatch, answer, scheme, needle):
    # the default 10 s, shortened for the suite; the silent port takes the whole wait, the others answer at once
    monkeypatch.setattr(cluster, "CONNECT_S", 0.5 if answer == "silent" and scheme == "tcp" else 1.0)
    monkeypatch.chdir(tmp_path)
    with _server(answer) as port:
        assert cli.main(["study", "doe", "--scheduler", f"{scheme}://127.0.0.1:{port}", "--out", "run"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and needle in err and f"--scheduler {scheme}://127.0.0.1:" in err
    assert not list(tmp_path.iterdir())  # refused before any work: no run folder, no store


@pytest.mark.parametrize("answer,gone", [("none", True), ("silent", False), ("close", False)])
def test_a_scheduler_is_gone_only_where_its_port_refuses(answer, gone):
    """How a study tells at once that its scheduler process ended: the port refuses; a port that accepts is not."""
    with _server(answer) as port:
        assert cluster.gone(f"tcp://127.0.0.1:{port}") is gone
    assert cluster.gone("inproc://127.0.0.1/1/2") is False  # nothing to probe: the client's timeout decides


def test_the_waits_on_an_address_are_bounded_within_30_s():
    """A refused address costs at most the connection and the handshake wait (each CONNECT_S)."""
    assert 2 * cluster.CONNECT_S <= 30 and cluster.WORKERS_WAIT_S <= 30


@pytest.mark.parametrize("text", ["tcp://127.0.0.1:abc", "tcp://127.0.0.1:70000", "tcp://[::1", "tcp://host:1/x"])
def test_a_malformed_address_is_refused(text):
    with pytest.raises(cluster.ClusterError, match="--scheduler"):
        cluster.parse_address(text)
    assert cluster.parse_address("127.0.0.1:8786") == ("127.0.0.1", 8786)
    assert cluster.parse_address("tcp://[::1]:9000") == ("::1", 9000)
    assert cluster.parse_address("tcp://localhost") == ("localhost", cluster.DEFAULT_PORT)


def test_a_scheduler_without_workers_says_so(tmp_path, capsys, monkeypatch, clusters):
    monkeypatch.setattr(cluster, "WORKERS_WAIT_S", 0.5)  # no worker ever joins this one
    monkeypatch.chdir(tmp_path)
    address = clusters["none"][0]
    assert cli.main(["study", "added-mass", "--scheduler", address, "--out", "run"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "the scheduler has no workers (waited 0.5 s)" in err
    assert f"dask worker {address}" in err and not list(tmp_path.iterdir())


# ------------------------------------------------------------------------------------------ orphans
def test_pool_workers_end_with_their_killed_client(tmp_path):
    if sizes.available_cpus() < 2:
        pytest.skip("a pool of two workers needs two CPUs")
    out, store = tmp_path / "doe", tmp_path / ".doe.store" / "store.sqlite"
    proc = _study(["doe", "--workers", "2", "--out", str(out)], delay=0.5)
    _wait_for_rows(store, proc, 1)
    kids = [k for k in psutil.Process(proc.pid).children() if "spawn_main" in " ".join(k.cmdline())]
    assert len(kids) == 2
    proc.send_signal(signal.SIGKILL)
    proc.communicate()
    alive = _alive_after(kids, timeout=15)
    for k in alive:
        k.kill()
    assert not alive, "pool workers outlived their client"


def _alive_after(procs, timeout: float) -> list:
    """Those of ``procs`` still running after up to ``timeout`` s. An orphan that has exited is ended here even while
    it waits as a zombie for init to reap it (which init here does about once a second)."""
    deadline, alive = time.monotonic() + timeout, list(procs)
    while alive and time.monotonic() < deadline:
        time.sleep(0.05)
        alive = [p for p in alive if _running(p)]
    return alive


def _running(p) -> bool:
    try:
        return p.status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


WATCHED_CHILD = """
import sys, time
from suv_mj.studies import runner
runner._PARENT_POLL_S = 0.05  # the watch's loop as it is, polled more often than each second: the suite waits less
runner._end_with_parent(int(sys.argv[1]), main_thread=False)  # the watch alone (no prctl)
print("ready", flush=True)
time.sleep(60)
"""
MIDDLE = """
import subprocess, sys, os, time
child = subprocess.Popen([sys.executable, "-c", sys.argv[1], str(os.getpid())], stdout=subprocess.PIPE, text=True)
child.stdout.readline()
print(child.pid, flush=True)
time.sleep(60)
"""


def test_the_parent_watch_ends_a_worker_whose_parent_is_killed():
    middle = subprocess.Popen([sys.executable, "-c", MIDDLE, WATCHED_CHILD], stdout=subprocess.PIPE, text=True)
    child = psutil.Process(int(middle.stdout.readline()))
    middle.kill()
    middle.wait()
    if _alive_after([child], timeout=15):
        child.kill()
        pytest.fail("the watched child outlived its parent")


# ------------------------------------------------------------------------------------------ the WAL
def _put(st: Store, rng, chunks: int) -> int:
    peak = 0
    for _ in range(chunks):
        X = rng.uniform(size=(512, 8))
        st.put("m", "s", list("abcdefgh"), X, design_hashes("m", "abcdefgh", X), np.zeros(512), np.zeros(512, complex))
        peak = max(peak, st.wal_bytes())
    return peak


@pytest.mark.parametrize("reader", ["idle", "polling"])
def test_the_wal_stays_bounded_beside_a_reader(tmp_path, monkeypatch, reader):
    monkeypatch.setattr(store_mod, "WAL_LIMIT", 2**20)
    path = tmp_path / "s.sqlite"
    st = Store(path)
    other = sqlite3.connect(path, timeout=5)
    stop = threading.Event()

    def poll():
        r = sqlite3.connect(path, timeout=5)
        while not stop.is_set():
            r.execute("SELECT COUNT(*) FROM results").fetchone()
        r.close()

    t = threading.Thread(target=poll)
    if reader == "polling":
        t.start()
    try:
        peak = _put(st, np.random.default_rng(0), 40)
    finally:
        stop.set()
        if reader == "polling":
            t.join()
    assert peak < 2**20 + 4 * 2**20  # the limit and what a chunk or two adds before the checkpoint
    st.close()
    other.close()
    assert not (tmp_path / "s.sqlite-wal").exists() or (tmp_path / "s.sqlite-wal").stat().st_size == 0


def test_a_reader_holding_a_transaction_is_named_and_the_wal_truncated_after(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(store_mod, "WAL_LIMIT", 2**20)
    # each commit past the limit tries a checkpoint that waits for the reader; this one holds its snapshot until
    # told, so the wait (100 ms a commit) is in vain however long it is: 1 ms here
    monkeypatch.setattr(store_mod, "_CHECKPOINT_WAIT_MS", 1)
    path = tmp_path / "s.sqlite"
    st = Store(path)
    rng = np.random.default_rng(0)
    _put(st, rng, 2)
    reader = sqlite3.connect(path, isolation_level=None)
    reader.execute("BEGIN")
    reader.execute("SELECT COUNT(*) FROM results").fetchone()  # a snapshot held open: the log cannot be reset
    pinned = _put(st, rng, 20)
    err = capsys.readouterr().err
    assert pinned > 4 * 2**20 and err.count("holds a transaction open") == 1 and str(path) in err
    reader.execute("COMMIT")
    _put(st, rng, 1)  # the next commit after the reader let go checkpoints and truncates
    assert st.wal_bytes() < 2**20
    assert st.count() == 23 * 512
    st.close()
    reader.close()
