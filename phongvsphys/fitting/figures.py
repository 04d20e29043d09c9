"""The figures of ``fit --all``, drawn in worker processes while the fits run.

Drawing is matplotlib's Python code (about 1.5 s per lobe figure on a 2-core machine, more
than the fit it shows), so :class:`FigureWorkers` hands each figure to a pool of processes
as soon as its data is there, and the fits go on meanwhile. The workers are started with
``spawn`` (never ``fork``: the parent runs drjit's worker threads) and import only
matplotlib and :mod:`phongvsphys.plots`; what they get is plain data (:func:`plain_lobe`,
:func:`plain_residual`), not drjit or mitsuba objects. A figure that fails raises its error
in the parent (:meth:`FigureWorkers.wait`), so a staged output folder is then discarded as
for any other error.
"""

from __future__ import annotations

import os
import signal
from types import SimpleNamespace

#: Most worker processes; fewer on a machine with fewer cores (the parent fits meanwhile).
MAX_WORKERS = 4


def plain_lobe(lobe) -> SimpleNamespace:
    """The fields of a :class:`phongvsphys.analysis.InPlaneLobe` that the plots read, as plain data."""
    return SimpleNamespace(theta_i_deg=lobe.theta_i_deg, theta_o_deg=lobe.theta_o_deg, brdf_cos=lobe.brdf_cos)


def plain_residual(residual) -> SimpleNamespace:
    """The fields of a :class:`phongvsphys.fitting.ResidualMap` that the plots read, as plain data."""
    return SimpleNamespace(share=residual.share, theta_h_edges=residual.theta_h_edges,
                           theta_d_edges=residual.theta_d_edges)


def _quiet_worker() -> None:
    # Ctrl-C reaches the whole process group: the parent reports it, once; a worker stays quiet
    # and is shut down by the parent.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _draw(name: str, args: tuple, kwargs: dict):
    from .. import plots

    return getattr(plots, name)(*args, **kwargs)


class FigureWorkers:
    """A pool of processes drawing functions of :mod:`phongvsphys.plots` (a context manager).

    Parameter ``workers``: number of processes (default: the machine's cores, at most
    :data:`MAX_WORKERS`); ``0`` draws each figure at once in this process.
    """

    def __init__(self, workers: int | None = None):
        count = min(MAX_WORKERS, os.cpu_count() or 1) if workers is None else int(workers)
        self.pool = None
        if count > 0:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor

            self.pool = ProcessPoolExecutor(max_workers=count, mp_context=multiprocessing.get_context("spawn"),
                                            initializer=_quiet_worker)
        self.futures = []

    def draw(self, name: str, *args, **kwargs) -> None:
        """Draw ``phongvsphys.plots.NAME(*args, **kwargs)`` (in a worker, or here without one)."""
        if self.pool is None:
            _draw(name, args, kwargs)
        else:
            self.futures.append(self.pool.submit(_draw, name, args, kwargs))

    def wait(self) -> None:
        """Wait for every figure; the first that failed raises its error here."""
        for future in self.futures:
            future.result()
        self.futures = []

    def __enter__(self) -> "FigureWorkers":
        return self

    def __exit__(self, kind, value, traceback) -> None:
        if self.pool is not None:
            # On an error (or Ctrl-C) the figures not yet drawn are dropped: their folder is discarded.
            self.pool.shutdown(wait=True, cancel_futures=kind is not None)
