"""One point of a sweep: run the error budget and flatten it into one tidy record.

:func:`run_point` is what a worker process executes, locally or on a Dask worker: it sets the
Mitsuba variant and Dr.Jit's thread count itself (a fresh worker has neither), builds the
point's scene, runs :func:`phongvsphys.budget` and returns a flat dict of plain values (one
Parquet row). A point that fails (bad parameters, a scene Mitsuba refuses) returns a record
with ``status = "failed"`` and its one-line error, so the other points go on.

Record columns: ``key``, ``index``, ``status``, ``error``, ``version``, ``variant``,
``worker``; the point's parameters under their own names; ``total.*`` (the lecture's image
against the physical reference over object pixels: CIEDE2000, FLIP, relative error, raw and
exposure-matched, and the exposure scale); ``noise.*`` (the reference against a reseeded
reference); ``step.NAME.*`` (each recorded step against the previous one: the same figures,
the noise multiple, the verdict, and CIEDE2000 over the probe's own material);
``shapley.FACTOR`` (order-independent shares, adding up to 1) and ``shapley.total``;
``validation.*``; ``stand_in``; ``seconds.*``.
"""

from __future__ import annotations

import json
import os
import socket
import time

FIGURES = ("ciede2000", "ciede2000_matched", "flip", "flip_matched", "relative_error", "relative_error_matched")
#: Columns that differ between two runs of the same point (timings, where it ran): the rest
#: of a record is determined by the point.
VOLATILE_PREFIXES = ("seconds.", "worker")
#: The sweep's probes name their probed material's BSDF this way.
PROBE_MATERIAL = "probe"


def _one_line(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {' '.join(str(exc).split())}"[:500]


def _configure(variant: str | None, threads: int | None) -> str:
    """Set the Mitsuba variant and Dr.Jit's thread count in this process; the variant's name.

    ``threads`` ``None``: on a Dask worker, the machine's cores divided by the worker's task
    threads (so that tasks running side by side do not oversubscribe the cores); elsewhere
    Dr.Jit's own default. (``drjit.set_thread_count`` takes effect at any time; the
    ``DRJIT_NUM_THREADS`` environment variable is not read by Dr.Jit 1.5.)
    """
    import phongvsphys  # first: it makes drjit load a libLLVM that works

    chosen = variant or phongvsphys.default_variant()
    phongvsphys.set_variant(chosen)
    import drjit as dr

    if threads is None:
        try:
            from distributed import get_worker

            threads = max(1, (os.cpu_count() or 1) // max(1, get_worker().state.nthreads))
        except (ImportError, ValueError, AttributeError):
            threads = None
    if threads is not None and dr.thread_count() != threads:
        dr.set_thread_count(int(threads))
    return chosen


def _figures(prefix: str, figures: dict, record: dict) -> None:
    for name in FIGURES:
        if name in figures:
            record[f"{prefix}.{name}"] = figures[name]


def run_point(task: dict) -> dict:
    """Run one point and return its record (see the module docstring).

    ``task``: ``key``, ``index``, ``params`` (the point's parameters), ``probe`` (a probe name)
    or ``scene`` (a scene file's path), ``steps`` (chain steps to record), ``seed``,
    ``variant`` (``None``: the best available on this worker), ``threads`` (Dr.Jit threads;
    ``None``: see :func:`_configure`).
    """
    from ..versions import PACKAGE_VERSION as __version__

    started = time.perf_counter()
    params = task["params"]
    record = {"key": task["key"], "index": int(task["index"]), "status": "ok", "error": None,
              "version": __version__, "variant": None, "worker": f"{socket.gethostname()}:{os.getpid()}", **params}
    try:
        record["variant"] = _configure(task.get("variant"), task.get("threads"))
        record.update(_budget_figures(task))
    except Exception as exc:  # noqa: BLE001 - a failed point is recorded with its error; the sweep goes on
        record["status"], record["error"] = "failed", _one_line(exc)
    record["seconds.point"] = time.perf_counter() - started
    return record


def _budget_figures(task: dict) -> dict:
    """The budget of ``task``'s point, flattened (the figure columns of a record)."""
    import phongvsphys
    from .. import metrics
    from .probes import PROBES

    params = task["params"]
    if task.get("probe") is not None:
        # The film and sampler of the probe are the point's; budget() would otherwise use its own spp.
        scene = PROBES[task["probe"]][0](**params)
        result = phongvsphys.budget(scene, spp=params["spp"], seed=task["seed"])
    else:
        result = phongvsphys.budget(task["scene"], size=params.get("size"), spp=params.get("spp"),
                                    seed=task["seed"])
    out: dict = {"width": result.width, "height": result.height, "spp_rendered": result.spp,
                 "object_pixels": int(result.masks.objects.sum())}
    # The whole divergence, lecture to reference, over the objects (what the atlas maps).
    total = metrics.masked_figures(result.steps[-1].image, result.steps[0].image, result.masks.objects,
                                   with_flip=False)  # FLIP is the slowest figure; the steps have it
    _figures("total", total, out)
    out["total.exposure_scale"] = total.get("exposure_scale")
    for name in ("ciede2000", "flip", "relative_error"):
        out[f"noise.{name}"] = result.noise_floor.get(name)
    for record in result.chain:
        if record["step"] not in task["steps"]:
            continue
        prefix = f"step.{record['step']}"
        _figures(prefix, record["delta"], out)
        for key in ("estimate", "low", "high"):
            out[f"{prefix}.{key}"] = record[key]
        out[f"{prefix}.resolved"] = bool(record["resolved"])
        out[f"{prefix}.perceptible"] = bool(record["perceptible"])
        probe = record["per_material"].get(PROBE_MATERIAL)
        out[f"{prefix}.probe_ciede2000"] = probe["ciede2000"] if probe else None
    for factor, share in result.shapley.items():
        out[f"shapley.{factor}"] = share
    out["shapley.total"] = result.shapley_total
    for factor, share in result.shapley_detail["matched"]["shares"].items():
        out[f"shapley_matched.{factor}"] = share
    for key in ("estimate", "low", "high"):
        out[f"total.rms_{key}"] = result.total[key]
    out["validation.passed"] = bool(result.validation.passed)
    for name, ratio in result.validation.ratios.items():
        out[f"validation.{name}_ratio"] = ratio
    out["stand_in"] = "; ".join(f"{s.bsdf_id} ({s.side}): {s.source}" for s in result.stand_ins) or None
    out["stand_in_json"] = json.dumps([s["stand_in"] for s in result.as_dict()["stand_ins"]], sort_keys=True)
    for name, seconds in result.seconds.items():
        out[f"seconds.{name}"] = seconds
    return out

