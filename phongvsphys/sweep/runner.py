"""Running a sweep: the points not yet stored, on local worker processes or a Dask cluster.

Both ways submit the same task (:func:`phongvsphys.sweep.point.run_point`) through a
``dask.distributed.Client``: locally to a ``LocalCluster`` of worker processes started for
the sweep (one task thread each, Dr.Jit's thread count set to the cores per worker, so the
cores are not oversubscribed), with ``scheduler`` to an existing cluster (``dask scheduler``
and ``dask worker`` processes, CPU or GPU). The client stores each record as it arrives, so
an interrupted sweep keeps every finished point and a rerun computes only what is missing.

Faults: a worker that dies in the middle of a point loses nothing. The scheduler hands the
point to another worker (up to ``distributed.scheduler.allowed-failures`` times; a point
that kills every worker it meets is recorded as failed with that message), and ``retries``
re-runs a task whose Python code raised outside the budget. Each task's Dask key is the
point's key, and records are stored under it: every point ends in the dataset exactly once.
"""

from __future__ import annotations

import logging
import os
import socket
import struct
import time
from dataclasses import dataclass

from .point import run_point
from .spec import Spec
from .store import PointStore, check_sweep_folder

#: Re-runs of a task whose code raised (a worker's death is counted by the scheduler instead).
RETRIES = 2
#: Seconds to connect to a ``--scheduler`` and receive its handshake (Dask's own connection
#: too), and to wait for one answer of the scheduler while the sweep runs.
CONNECT_TIMEOUT = 10.0
#: The largest first message taken for a Dask scheduler's handshake (a few hundred bytes):
#: a server that sends anything else first (an SSH banner) is no Dask scheduler.
MAX_HANDSHAKE_BYTES = 1 << 20
#: Default seconds a sweep waits while its cluster has no worker, before it gives up.
WAIT_FOR_WORKERS = 120.0
#: Seconds the scheduler may be unreachable in the middle of a sweep before it gives up.
LOST_TIMEOUT = 30.0
#: Seconds between two looks at the cluster while no point arrives.
POLL_SECONDS = 1.0


@dataclass
class SweepRun:
    """What :func:`run_sweep` did: ``points`` (in the spec), ``skipped`` (already stored),
    ``computed`` and ``failed`` (of those run now), ``seconds`` (wall time of the
    computation), ``workers`` (processes used; 0 in-process), ``directory``, ``damaged``
    (stored files of the spec's points that were no whole record, computed again),
    ``retried`` (points stored as failed, computed again by ``retry_failed``)."""

    points: int
    skipped: int
    computed: int
    failed: int
    seconds: float
    workers: int
    directory: str
    damaged: int = 0
    retried: int = 0

    @property
    def rate(self) -> float | None:
        """Points computed per second of wall time (``None`` if nothing was computed)."""
        return self.computed / self.seconds if self.computed and self.seconds > 0 else None


def _tasks(spec: Spec, points, variant, threads) -> list:
    return [{"key": p.key, "index": p.index, "params": p.params, "probe": spec.probe, "scene": spec.scene,
             "steps": list(spec.steps), "seed": spec.seed, "variant": variant, "threads": threads}
            for p in points]


def manifest(spec: Spec, points, quick: bool) -> dict:
    """The sweep's description written beside its data (``sweep.json``)."""
    from ..versions import PACKAGE_VERSION as __version__

    return {"title": spec.title, "spec_path": os.path.abspath(spec.path) if spec.path else None,
            "spec": spec.text, "probe": spec.probe, "scene": spec.scene, "axes": list(spec.axis_names),
            "base": spec.base, "method": spec.method, "seed": spec.seed, "steps": list(spec.steps),
            "quick": quick, "version": __version__, "keys": [p.key for p in points]}


def default_workers() -> int:
    """Local worker processes by default: one per core, each with one Dr.Jit thread (the
    budget's metrics, FLIP and CIEDE2000, run on one thread, so processes scale where
    threads do not; ``phongvsphys bench`` measures it)."""
    return max(1, os.cpu_count() or 1)


def check_variant(variant: str | None) -> None:
    """A one-line ``VariantUnavailableError`` unless ``variant`` (``None``: each worker's
    best) is one the budget runs in (:data:`phongvsphys.backend.TOOL_VARIANTS`): a point in
    another would fail, and be stored as failed."""
    from ..backend import TOOL_VARIANTS
    from ..errors import VariantUnavailableError

    if variant is not None and variant not in TOOL_VARIANTS:
        raise VariantUnavailableError(f"--variant {variant!r}: a sweep's points run in one of "
                                      f"{', '.join(TOOL_VARIANTS)}")


def _listed(keys) -> str:
    return ", ".join(keys[:3]) + (f" and {len(keys) - 3} more" if len(keys) > 3 else "")


def run_sweep(spec: Spec, out_dir, *, workers: int | None = None, scheduler: str | None = None,
              variant: str | None = None, quick: bool = False, progress=None, client=None,
              retry_failed: bool = False, notice=None, wait_for_workers: float = WAIT_FOR_WORKERS) -> SweepRun:
    """Compute and store every point of ``spec`` that ``out_dir`` does not hold yet.

    Parameters: ``spec`` (:class:`~phongvsphys.sweep.spec.Spec`); ``out_dir``, the dataset's
    folder; ``workers``, local worker processes (default :func:`default_workers`; 0 runs the
    points in this process, one after the other); ``scheduler``, the address of a Dask
    scheduler to run on instead (``tcp://host:8786``); ``variant``, the Mitsuba variant every
    worker sets (``None``: each worker's best, e.g. ``cuda_ad_rgb`` on GPU workers);
    ``quick``, every point at 16 x 16 px, 4 spp; ``progress``, a callable receiving
    ``(record, done, failed, remaining, rate)`` after each stored point (it may raise to
    stop the sweep: what was stored stays); ``client``, an existing
    ``dask.distributed.Client`` to use (its cluster is not closed). Local workers are spawned
    processes: a script that calls this with ``workers`` > 0 needs Python's
    ``if __name__ == "__main__":`` guard (the ``phongvsphys`` command has it);
    ``retry_failed``, compute again the points stored as failed; ``notice``, a callable
    receiving a one-line message (stored files found damaged, computed again);
    ``wait_for_workers``, seconds a cluster may have no worker before the sweep gives up
    (``TimeoutError``; a scheduler unreachable for :data:`LOST_TIMEOUT` s: ``ConnectionError``;
    either way what was stored stays).
    """
    check_sweep_folder(out_dir)  # before any work: a folder of the user's is never written
    check_variant(variant)
    points = spec.points(quick=quick)
    store = PointStore(out_dir)
    statuses, damaged = store.scan()
    wanted = {p.key for p in points}
    retried = {k for k, status in statuses.items() if status != "ok" and k in wanted} if retry_failed else set()
    stored = set(statuses) - retried
    damaged = sorted(set(damaged) & wanted)
    if damaged and notice is not None:
        notice(f"{len(damaged)} stored point file(s) damaged (unreadable, or not that point's record), "
               f"computed again: {_listed(damaged)}")
    todo = [p for p in points if p.key not in stored]
    counts = {"done": 0, "failed": 0}
    started = time.perf_counter()

    def finished(record: dict) -> None:
        if not counts["done"]:  # with the first record, not before: a sweep that never starts writes nothing
            store.write_manifest(manifest(spec, points, quick))
        store.write(record)
        counts["done"] += 1
        counts["failed"] += record["status"] != "ok"
        if progress is not None:
            elapsed = time.perf_counter() - started
            progress(record, counts["done"], counts["failed"], len(todo) - counts["done"],
                     counts["done"] / elapsed if elapsed > 0 else None)

    if workers is not None and workers < 0:
        raise ValueError(f"--workers must be 0 or more, got {workers}")
    used = 0
    if todo and client is None and scheduler is None and workers == 0:
        threads = os.cpu_count() or 1
        for task in _tasks(spec, todo, variant, threads):
            finished(run_point(task))
    elif todo:
        used = _run_on_dask(spec, todo, variant, workers, scheduler, client, finished, wait_for_workers)
    if not todo and stored:
        store.write_manifest(manifest(spec, points, quick))
    return SweepRun(points=len(points), skipped=len(points) - len(todo), computed=counts["done"],
                    failed=counts["failed"], seconds=time.perf_counter() - started, workers=used,
                    directory=store.directory, damaged=len(damaged), retried=len(retried))


def _receive(connection, count: int, deadline: float) -> bytes:
    """Exactly ``count`` bytes from ``connection`` before ``deadline`` (``time.monotonic``);
    ``socket.timeout`` after it, ``EOFError`` if the peer closes first."""
    data = bytearray()
    while len(data) < count:
        connection.settimeout(max(0.01, deadline - time.monotonic()))
        chunk = connection.recv(min(count - len(data), 1 << 16))
        if not chunk:
            raise EOFError
        data += chunk
    return bytes(data)


def check_scheduler(address: str, timeout: float | None = None) -> None:
    """A one-line ``ConnectionError`` unless the server at ``address`` (``tcp://HOST:PORT``)
    answers as a Dask scheduler within ``timeout`` seconds (default :data:`CONNECT_TIMEOUT`).

    Dask's own connection trusts the first 8 bytes it reads as a message's length: a server
    that sends something else first (an SSH banner) makes it allocate exabytes, and one that
    accepts and stays silent (an HTTP server) makes it wait for minutes. A scheduler sends its
    handshake as soon as it accepts; here it is read, bounded in time and size, and dropped.
    Other protocols than ``tcp`` (``tls://``, ``ucx://``) are left to Dask.
    """
    timeout = CONNECT_TIMEOUT if timeout is None else timeout
    scheme, sep, rest = address.partition("://")
    if not sep:
        scheme, rest = "tcp", address
    if scheme != "tcp":
        return
    host, _, port = rest.rpartition(":")
    host = host.strip("[]")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ConnectionError(f"--scheduler {address}: give the scheduler's address as tcp://HOST:PORT")
    deadline = time.monotonic() + timeout
    try:
        with socket.create_connection((host, int(port)), timeout=timeout) as connection:
            (size,) = struct.unpack("Q", _receive(connection, 8, deadline))  # Dask's length prefix
            if not 0 < size <= MAX_HANDSHAKE_BYTES:
                raise ValueError
            from distributed.protocol.utils import unpack_frames

            frames, _ = unpack_frames(_receive(connection, size, deadline), partial=True)
            if not frames:
                raise ValueError
    except ConnectionRefusedError:
        raise ConnectionError(f"--scheduler {address}: cannot connect (connection refused: no scheduler "
                              f"listens there)") from None
    except (socket.timeout, TimeoutError):
        raise ConnectionError(f"--scheduler {address}: did not answer as a Dask scheduler within "
                              f"{timeout:g} s") from None
    except (ValueError, EOFError, struct.error):
        raise ConnectionError(f"--scheduler {address}: not a Dask scheduler (it answered something else "
                              f"than Dask's handshake)") from None
    except OSError as exc:
        raise ConnectionError(f"--scheduler {address}: cannot connect ({' '.join(str(exc).split())})") from None


def _connect(workers, scheduler):
    """A client of the cluster at ``scheduler``, or of a new local cluster of ``workers``
    processes with one task thread each; and whether the cluster is ours to close."""
    from distributed import Client, LocalCluster

    if scheduler is not None:
        check_scheduler(scheduler)
        try:
            return Client(scheduler, timeout=f"{CONNECT_TIMEOUT:g}s"), False
        except (OSError, TimeoutError) as exc:
            raise ConnectionError(f"--scheduler {scheduler}: cannot connect ({' '.join(str(exc).split())})") from None
    workers = default_workers() if workers is None else workers
    # ":0": the dashboard on a free port (the default 8787 may be another cluster's).
    # silence_logs: the workers' warnings below ERROR are Dask's own, not the sweep's (an
    # interrupted sweep closes its workers in the middle of a point: a CancelledError warning).
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                           silence_logs=logging.ERROR)
    return Client(cluster), True


class _Watch:
    """Looks at the cluster while no point arrives: a one-line error once it has had no
    worker for ``wait_for_workers`` seconds (``TimeoutError``), or its scheduler has been
    unreachable for :data:`LOST_TIMEOUT` seconds (``ConnectionError``). Parameters:
    ``client``, ``scheduler`` (the ``--scheduler`` address, for the message; ``None``: a
    cluster of the sweep's own, or the caller's client), ``wait_for_workers``."""

    def __init__(self, client, scheduler: str | None, wait_for_workers: float):
        self.client, self.scheduler, self.wait = client, scheduler, wait_for_workers
        self.label = f"--scheduler {scheduler}" if scheduler else "the sweep's cluster"
        self.last_look = self.idle_since = self.lost_since = None

    def lost(self) -> ConnectionError:
        """The error that ends a sweep whose scheduler is gone."""
        return ConnectionError(f"{self.label}: lost the scheduler (no answer for {LOST_TIMEOUT:g} s); "
                               f"the points stored so far are kept: rerun the sweep to go on")

    def until_connected(self) -> None:
        """Return once the client is connected; raise :meth:`lost` if it closed, or does not
        reconnect within :data:`LOST_TIMEOUT` seconds."""
        deadline = time.monotonic() + LOST_TIMEOUT
        while self.client.status != "running":
            if self.client.status in ("closing", "closed") or time.monotonic() > deadline:
                raise self.lost()
            time.sleep(0.1)

    def arrived(self) -> None:
        """A point arrived: the cluster works."""
        self.idle_since = self.lost_since = None

    def look(self) -> None:
        now = time.monotonic()
        if self.last_look is not None and now - self.last_look < POLL_SECONDS:
            return
        self.last_look = now
        try:
            workers = len(self.client.nthreads(callback_timeout=CONNECT_TIMEOUT)) \
                if self.client.status == "running" else None
        except Exception:  # noqa: BLE001 - any failure to get an answer: unreachable, timed
            workers = None
        now = time.monotonic()
        kept = "the points stored so far are kept: rerun the sweep to go on"
        if workers is None:
            self.lost_since = self.lost_since or now
            if now - self.lost_since >= LOST_TIMEOUT or self.client.status in ("closing", "closed"):
                raise self.lost()
            return
        self.lost_since = None
        if workers:
            self.idle_since = None
            return
        self.idle_since = self.idle_since or now
        if now - self.idle_since >= self.wait:
            start = f"start one with 'dask worker {self.scheduler}', or " if self.scheduler else ""
            raise TimeoutError(f"{self.label}: no worker for {self.wait:g} s ({start}wait longer with "
                               f"--wait-for-workers); {kept}")


def _arrivals(pending, watch: _Watch):
    """The futures of ``pending`` (``distributed.as_completed``) as they complete, looking at
    the cluster with ``watch`` while none does (a plain ``for`` over ``pending`` would wait
    forever on a cluster without workers or a dead scheduler)."""
    while not pending.is_empty():
        if pending.has_ready():
            for future in pending.next_batch(block=False):
                watch.arrived()
                yield future
            continue
        watch.look()
        time.sleep(0.05)


class _DaskCancelBug(logging.Filter):
    """Drops one log record: distributed 2026.x's ``sync`` adds a ``cancel`` callback when
    Ctrl-C arrives, which raises ``NameError`` on the client's loop if the interrupt came
    before its coroutine started (``future`` is not yet bound in ``distributed.utils.sync``).
    Tornado logs that traceback beside the sweep's ``phongvsphys: interrupted``; nothing was
    running to cancel, so nothing is lost by dropping it."""

    def filter(self, record: logging.LogRecord) -> bool:
        error = record.exc_info[1] if record.exc_info else None
        return not (isinstance(error, NameError) and "'future'" in str(error)
                    and "sync.<locals>.cancel" in record.getMessage())


def _drop_dask_cancel_bug() -> None:
    """Install :class:`_DaskCancelBug` on Tornado's callback logger, once; it stays, since
    the callback may run after the sweep returns, while the process exits."""
    log = logging.getLogger("tornado.application")
    if not any(isinstance(f, _DaskCancelBug) for f in log.filters):
        log.addFilter(_DaskCancelBug())


def _run_on_dask(spec, todo, variant, workers, scheduler, client, finished,
                 wait_for_workers: float = WAIT_FOR_WORKERS) -> int:
    """Submit ``todo`` to a Dask cluster and hand each record to ``finished``; the number of
    worker processes the cluster had."""
    import distributed  # noqa: F401 - first: importing it sets its loggers' levels from Dask's config

    _drop_dask_cancel_bug()

    # The client's own reconnection errors (a scheduler gone) are said by the sweep in one line.
    client_log = logging.getLogger("distributed.client")
    level = client_log.level
    client_log.setLevel(logging.CRITICAL)
    try:
        return _submit_all(spec, todo, variant, workers, scheduler, client, finished, wait_for_workers)
    finally:
        client_log.setLevel(level)


def _submit_all(spec, todo, variant, workers, scheduler, client, finished, wait_for_workers) -> int:
    """:func:`_run_on_dask`'s work (the same parameters)."""
    from distributed import as_completed

    own = client is None
    cluster_owned = False
    if own:
        client, cluster_owned = _connect(workers, scheduler)
    threads = None
    if cluster_owned:  # local workers share this machine's cores
        threads = max(1, (os.cpu_count() or 1) // max(1, len(client.scheduler_info()["workers"])))
    try:
        tasks = _tasks(spec, todo, variant, threads)
        futures = [client.submit(run_point, task, key=f"phongvsphys-point-{task['key']}", pure=False,
                                 retries=RETRIES) for task in tasks]
        by_future = dict(zip(futures, tasks))
        attempts = {task["key"]: 0 for task in tasks}
        pending = as_completed(futures)
        watch = _Watch(client, scheduler, wait_for_workers)
        for future in _arrivals(pending, watch):
            task = by_future.pop(future)
            try:
                record = future.result(timeout=LOST_TIMEOUT)  # a record is small: no answer is a lost scheduler
            except Exception as exc:  # noqa: BLE001 - sorted below
                # A point's own error comes back as a failed record (run_point catches it). What
                # reaches here is the cluster's: KilledWorker (the point killed every worker it
                # met: a failure of the point, stored), or a fault of the client's connection,
                # which says nothing about the point: submitted again, as Dask's retries would,
                # once the client is connected (a scheduler that is gone ends the sweep, and no
                # point is stored as failed for it).
                attempts[task["key"]] += 1
                if type(exc).__name__ != "KilledWorker" and attempts[task["key"]] <= RETRIES:
                    watch.until_connected()
                    try:
                        again = client.submit(run_point, task, pure=False, retries=RETRIES,
                                              key=f"phongvsphys-point-{task['key']}-again{attempts[task['key']]}")
                    except Exception:  # noqa: BLE001 - a client closed meanwhile: the scheduler is gone
                        raise watch.lost() from None
                    by_future[again] = task
                    pending.add(again)
                    future.release()
                    continue
                record = {"key": task["key"], "index": task["index"], "status": "failed",
                          "error": f"{type(exc).__name__}: {' '.join(str(exc).split())}"[:500], **task["params"]}
            finished(record)
            future.release()
        return len(client.scheduler_info()["workers"])
    finally:
        if own:
            cluster = client.cluster if cluster_owned else None
            client.close()
            if cluster is not None:
                cluster.close()


def progress_printer(total: int, stream=None):
    """A context manager yielding a ``progress`` callable for :func:`run_sweep`: the package's
    progress (:func:`phongvsphys.progress.progress`: a bar when ``stream``, default stderr, is
    a terminal, otherwise one line per point) with each point's state, the failed and
    remaining counts and the rate. ``total``: the spec's points, stored ones included; a point
    is numbered ``total - remaining`` (a resumed sweep goes on from the stored count)."""
    import contextlib

    from ..progress import progress

    @contextlib.contextmanager
    def manager():
        with progress(total, "sweep", stream=stream, elapsed=False) as step:
            def update(record, done, failed, remaining, rate):
                state = "ok" if record["status"] == "ok" else f"FAILED ({record['error']})"
                rate_text = f"{rate:.3f} points/s" if rate else "-"
                step(f"point {record['index']} {state} (failed {failed}, remaining {remaining}, {rate_text})",
                     completed=total - remaining)
            yield update

    return manager()
