"""How fast the evaluator shades, against plain NumPy and against this machine's memory bound.

:func:`run_benchmark` times, in one process and on the same inputs:

1. ``evaluator``: :func:`phongvsphys.render.evaluator.shade` in the lecture convention, ``pixels``
   points x ``lights`` point lights (with attenuation), Dr.Jit inputs and output. The first
   call (which compiles, or loads from Dr.Jit's disk cache) is timed separately; the steady
   state is the median of ``repeats`` further calls, each ``shade`` + ``dr.eval`` +
   ``dr.sync_thread`` (so the Python overhead of a call is included).
2. ``numpy``: the same equation written plainly with vectorised NumPy on float32 ``(N, 3)``
   arrays, as a user would (:func:`numpy_lecture`).
3. ``streaming``: a Dr.Jit kernel that reads the same inputs (position and normal, 24
   bytes per point) and writes the same output (12 bytes) with one add per channel and no
   lighting: the memory bound of this machine for this data.

Ratios: ``numpy / evaluator`` (goal >= 100) and ``evaluator / streaming`` (goal <= 1.5); the
evaluator's time has a goal of its own (15 ms for 1 M points x 8 lights), and its kernel's
operation count (per point, and per point and light) is reported beside it.
Peak memory: Dr.Jit's allocator watermark, NumPy's traced peak (``tracemalloc``, in a Python
process of its own: :func:`traced_numpy_peak_mib`), and the process's peak resident set
(``getrusage``).
"""

from __future__ import annotations

import platform
import resource
import statistics
import subprocess
import sys
import time
import tracemalloc

import numpy as np

from .errors import UserError

MIB = 1024.0 * 1024.0

#: Goals of the speed issue, for 1 M points x 8 point lights in the lecture convention.
NUMPY_RATIO_GOAL = 100.0
EVALUATOR_GOAL_S = 0.015


def make_inputs(pixels: int, lights: int, seed: int = 0):
    """Deterministic inputs: points on a bumpy plane seen from above, ``lights`` point lights.

    Returns ``(position, normal, eye, material, light_list)`` with NumPy float32 (N, 3) arrays.
    """
    from .lights import Material, PointLight

    rng = np.random.default_rng(seed)
    side = int(np.ceil(np.sqrt(pixels)))
    index = np.arange(pixels)
    x = (index % side) / side * 4.0 - 2.0
    y = (index // side) / side * 4.0 - 2.0
    position = np.stack([x, y, 0.1 * np.sin(3 * x) * np.cos(3 * y)], axis=1).astype(np.float32)
    normal = (np.array([0.0, 0.0, 1.0]) + 0.3 * rng.normal(size=(pixels, 3))).astype(np.float32)
    eye = (0.5, -0.5, 6.0)
    material = Material(ambient=0.1, diffuse=(0.6, 0.4, 0.3), specular=0.3, shininess=32.0)
    light_list = [PointLight(tuple(rng.uniform(-3, 3, 2)) + (float(rng.uniform(1, 4)),),
                             tuple(rng.uniform(0.2, 1.0, 3)), attenuation=(1.0, 0.05, 0.02))
                  for _ in range(lights)]
    return position, normal, eye, material, light_list


def numpy_lecture(position, normal, eye, material, lights):
    """The lecture's equation (point lights only), written plainly with NumPy.

    ``I = k_a I_a + sum_i f_att,i I_i (k_d (N.L)+ + k_s ((V.R)+)^n [N.L > 0])``, with
    ``f_att = 1/(c1 + c2 d + c3 d^2)`` and no ambient light. This is the baseline a user would
    write, deliberately independent of :mod:`phongvsphys.model`.
    """
    n = normal / np.linalg.norm(normal, axis=1, keepdims=True)
    v = np.asarray(eye, dtype=np.float32) - position
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    colour = np.zeros_like(position)
    k_d = np.asarray(material.diffuse, dtype=np.float32)
    k_s = np.asarray(material.specular, dtype=np.float32)
    for light in lights:
        l = np.asarray(light.position, dtype=np.float32) - position
        d = np.linalg.norm(l, axis=1, keepdims=True)
        l /= d
        n_dot_l = np.sum(n * l, axis=1, keepdims=True)
        r = 2.0 * n_dot_l * n - l
        v_dot_r = np.clip(np.sum(v * r, axis=1, keepdims=True), 0.0, None)
        specular = np.where(n_dot_l > 0.0, v_dot_r ** np.float32(material.shininess), 0.0)
        c1, c2, c3 = light.attenuation
        f_att = 1.0 / (c1 + c2 * d + c3 * d * d)
        colour += (f_att * np.asarray(light.intensity, dtype=np.float32)
                   * (k_d * np.clip(n_dot_l, 0.0, None) + k_s * specular))
    return colour


def _kernel_stats(history):
    """Sum of codegen+backend (compile) and execution times, in seconds, of JIT kernels."""
    import drjit as dr
    jit = [k for k in history if k["type"] == dr.KernelType.JIT]
    return {
        "kernels": len(jit),
        "operations": sum(k.get("operation_count", 0) for k in jit),
        "compile_s": sum(k.get("codegen_time", 0.0) + k.get("backend_time", 0.0) for k in jit) / 1e3,
        "execution_s": sum(k.get("execution_time", 0.0) for k in history) / 1e3,
        "from_disk_cache": any(k.get("cache_disk", 0) for k in jit),
        "cache_hits": sum(1 for k in jit if k.get("cache_hit", 0)),
    }


def _timed(function, repeats):
    import drjit as dr
    times, stats = [], []
    for _ in range(repeats):
        dr.kernel_history()  # reading the history clears it
        start = time.perf_counter()
        result = function()
        dr.eval(result)
        dr.sync_thread()
        times.append(time.perf_counter() - start)
        stats.append(_kernel_stats(dr.kernel_history()))
        del result
    return times, stats


def traced_numpy_peak_mib(pixels: int, lights: int, seed: int) -> float:
    """The peak of NumPy's traced allocations (MiB, ``tracemalloc``) in one run of
    :func:`numpy_lecture` on ``make_inputs(pixels, lights, seed)``, measured in a fresh Python
    process.

    Why not here: Dr.Jit releases the NumPy arrays it maps (every ``mi.Float(numpy_array)`` on
    the LLVM backend) from a thread of its own, which enters Python with ``PyGILState_Ensure``.
    In CPython 3.11, a thread state allocated while ``tracemalloc`` traces, whose thread gets
    the GIL only after tracing stopped, crashes the process in ``traceback_new`` (a
    segmentation fault, seen in the test suite right after this benchmark; core dump:
    drjit's cleanup thread, ``PyGILState_Ensure`` -> ``alloc_threadstate`` ->
    ``tracemalloc_raw_calloc``). A fresh process has mapped no array, so that thread has
    nothing to release while tracing is on.
    """
    code = ("import sys; from phongvsphys.bench import _traced_numpy_peak_here; "
            "print(_traced_numpy_peak_here(*map(int, sys.argv[1:])))")
    done = subprocess.run([sys.executable, "-c", code, str(pixels), str(lights), str(seed)],
                          capture_output=True, text=True)
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["no message"])[-1]
        raise UserError(f"the NumPy baseline's memory could not be measured (exit {done.returncode}): {last}")
    return float(done.stdout.split()[-1])


def _traced_numpy_peak_here(pixels: int, lights: int, seed: int) -> float:
    """:func:`traced_numpy_peak_mib` in this process (which must have mapped no NumPy array into Dr.Jit)."""
    position, normal, eye, material, light_list = make_inputs(pixels, lights, seed)
    tracemalloc.start()
    try:
        numpy_lecture(position, normal, eye, material, light_list)
        return tracemalloc.get_traced_memory()[1] / MIB
    finally:
        tracemalloc.stop()


def run_benchmark(pixels: int = 1_000_000, lights: int = 8, repeats: int = 5, numpy_repeats: int = 2,
                  variant: str | None = None, seed: int = 0) -> dict:
    """Run the three measurements and return a JSON-ready dict of figures.

    Parameters: ``pixels`` (points shaded, >= 1); ``lights`` (point lights, >= 1); ``repeats``
    (timed evaluator / streaming calls after the first, >= 1; the median is reported);
    ``numpy_repeats`` (timed NumPy runs, >= 1; the median is reported); ``variant`` (Mitsuba
    variant, default :func:`phongvsphys.set_variant`'s choice); ``seed`` (input generator).
    """
    for name, value in (("pixels", pixels), ("lights", lights), ("repeats", repeats),
                        ("numpy_repeats", numpy_repeats)):
        if int(value) != value or value < 1:
            raise UserError(f"{name} must be an integer >= 1, got {value!r}")
    from .backend import set_tool_variant
    variant = set_tool_variant(variant)
    import drjit as dr
    import mitsuba as mi

    from .render.evaluator import shade

    position_np, normal_np, eye, material, light_list = make_inputs(pixels, lights, seed)
    backend = dr.backend_v(mi.Float)
    position = mi.Point3f(np.ascontiguousarray(position_np.T))
    normal = mi.Vector3f(np.ascontiguousarray(normal_np.T))
    dr.eval(position, normal)
    dr.sync_thread()
    dr.flush_malloc_cache()
    dr.detail.malloc_clear_statistics()
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    try:
        # 1. The evaluator: the first call compiles; then the steady state.
        def evaluate():
            return shade(position, normal, eye, material, light_list, "lecture")

        first_times, first_stats = _timed(evaluate, 1)
        times, stats = _timed(evaluate, repeats)
        evaluator = {
            "first_call_s": first_times[0],
            "compile_s": first_stats[0]["compile_s"],
            "compile_from_disk_cache": first_stats[0]["from_disk_cache"],
            "median_s": statistics.median(times),
            "min_s": min(times),
            "kernel_execution_median_s": statistics.median(s["execution_s"] for s in stats),
            "kernels_per_call": stats[-1]["kernels"],
            # What one point (one SIMD lane) of the call's kernels executes, and per light.
            "operations_per_point": first_stats[0]["operations"],
            "operations_per_point_and_light": first_stats[0]["operations"] / lights,
            "recompiled_in_steady_state": any(s["cache_hits"] < s["kernels"] for s in stats),
            "peak_memory_mib": dr.detail.malloc_watermark(backend) / MIB,
        }

        # 3. The streaming bound: same bytes in and out, one add per channel.
        dr.flush_malloc_cache()
        dr.detail.malloc_clear_statistics()

        def stream():
            return mi.Color3f(position.x + normal.x, position.y + normal.y, position.z + normal.z)

        _timed(stream, 1)
        stream_times, stream_stats = _timed(stream, repeats)
        bytes_moved = pixels * 4 * (6 + 3)
        streaming = {
            "median_s": statistics.median(stream_times),
            "min_s": min(stream_times),
            "kernel_execution_median_s": statistics.median(s["execution_s"] for s in stream_stats),
            "bytes": bytes_moved,
            "bandwidth_gb_s": bytes_moved / statistics.median(stream_times) / 1e9,
            "peak_memory_mib": dr.detail.malloc_watermark(backend) / MIB,
        }
    finally:
        dr.set_flag(dr.JitFlag.KernelHistory, False)
    rss_after_drjit = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0

    # 2. NumPy: its times here, its peak traced allocation in a process of its own.
    numpy_times = []
    for _ in range(numpy_repeats):
        start = time.perf_counter()
        numpy_result = numpy_lecture(position_np, normal_np, eye, material, light_list)
        numpy_times.append(time.perf_counter() - start)
    numpy_peak = traced_numpy_peak_mib(pixels, lights, seed)
    numpy_figures = {"median_s": statistics.median(numpy_times), "min_s": min(numpy_times),
                     "peak_traced_memory_mib": numpy_peak}

    # The two implementations must agree, or the timing compares different work.
    drjit_result = np.asarray(shade(position, normal, eye, material, light_list, "lecture")).T
    max_difference = float(np.max(np.abs(drjit_result - numpy_result)))

    return {
        # os.uname() only: platform.platform() / processor() spawn `uname -p` in a subprocess,
        # and forking beside drjit's worker threads is best avoided.
        "machine": {"platform": f"{platform.system()}-{platform.release()}", "processor": platform.machine(),
                    "python": sys.version.split()[0], "variant": variant, "cpu": cpu_description(),
                    "drjit_threads": dr.thread_count() if backend == dr.JitBackend.LLVM else None},
        "size": {"pixels": pixels, "lights": lights, "convention": "lecture", "repeats": repeats},
        "evaluator": evaluator,
        "numpy": numpy_figures,
        "streaming": streaming,
        "ratios": {
            "numpy_over_evaluator": numpy_figures["median_s"] / evaluator["median_s"],
            "evaluator_over_streaming": evaluator["median_s"] / streaming["median_s"],
            "evaluator_over_streaming_kernel_only": (evaluator["kernel_execution_median_s"]
                                                     / max(streaming["kernel_execution_median_s"], 1e-12)),
        },
        "goals": {"numpy_over_evaluator_at_least": NUMPY_RATIO_GOAL, "evaluator_over_streaming_at_most": 1.5,
                  "evaluator_median_at_most_s": EVALUATOR_GOAL_S},
        "agreement_max_abs_difference": max_difference,
        "process_peak_rss_mib": {"after_drjit": rss_after_drjit,
                                 "after_numpy": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0},
    }


#: Vector extensions that decide how wide Dr.Jit's LLVM kernels are, widest first.
SIMD_FLAGS = ("avx512f", "avx2", "avx", "sse4_2", "asimd")


def cpu_description(cpuinfo: str | None = None) -> dict:
    """The processor's model name and its widest vector extension of :data:`SIMD_FLAGS`
    (``None`` where unknown), from ``/proc/cpuinfo`` (or the text ``cpuinfo``).

    Dr.Jit's LLVM kernels are as wide as the host's vectors (16 floats with AVX-512, 8 with
    AVX2), so a virtual machine moved to another host can run them at half the speed while
    NumPy and FLIP change little: figures compare only within one ``simd``."""
    if cpuinfo is None:
        try:
            with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as handle:
                cpuinfo = handle.read()
        except OSError:
            return {"model": None, "simd": None}
    fields = {}
    for line in cpuinfo.splitlines():
        key, colon, value = line.partition(":")
        if colon and key.strip() not in fields:
            fields[key.strip()] = value.strip()
    flags = set((fields.get("flags") or fields.get("Features") or "").split())
    return {"model": fields.get("model name"), "simd": next((f for f in SIMD_FLAGS if f in flags), None)}


def format_report(figures: dict) -> str:
    """The figures as a few human-readable lines."""
    e, n, s, r = figures["evaluator"], figures["numpy"], figures["streaming"], figures["ratios"]
    size = figures["size"]
    machine = figures["machine"]
    lines = [
        f"phongvsphys bench: {size['pixels']:,} points x {size['lights']} point lights, lecture convention, "
        f"variant {machine['variant']} ({machine['processor']}, {_cpu_words(machine.get('cpu'))}, "
        f"drjit threads: {machine['drjit_threads']})",
        f"  evaluator  first call {e['first_call_s'] * 1e3:9.2f} ms (compile {e['compile_s'] * 1e3:.2f} ms"
        f"{', from disk cache' if e['compile_from_disk_cache'] else ''}), "
        f"steady {e['median_s'] * 1e3:9.3f} ms median (goal <= {figures['goals']['evaluator_median_at_most_s'] * 1e3:g} ms; "
        f"kernels {e['kernel_execution_median_s'] * 1e3:.3f} ms), peak {e['peak_memory_mib']:.2f} MiB",
        f"             {e['operations_per_point']} operations per point, {e['operations_per_point_and_light']:.0f} "
        f"per point and light",
        f"  numpy                steady {n['median_s'] * 1e3:9.3f} ms median, peak traced {n['peak_traced_memory_mib']:.1f} MiB",
        f"  streaming            steady {s['median_s'] * 1e3:9.3f} ms median (kernel {s['kernel_execution_median_s'] * 1e3:.3f} ms), "
        f"{s['bandwidth_gb_s']:.1f} GB/s over {s['bytes'] / 1e6:.1f} MB",
        f"  numpy / evaluator     {r['numpy_over_evaluator']:8.1f}x   (goal >= {figures['goals']['numpy_over_evaluator_at_least']:g}x)",
        f"  evaluator / streaming {r['evaluator_over_streaming']:8.2f}x   (goal <= 1.5x; kernels only: "
        f"{r['evaluator_over_streaming_kernel_only']:.2f}x)",
        f"  max |evaluator - numpy| = {figures['agreement_max_abs_difference']:.2e}; process peak RSS "
        f"{figures['process_peak_rss_mib']['after_numpy']:.0f} MiB",
    ]
    fit = figures.get("fit_all")
    if fit is not None:
        lines.append(f"  fit --all cold        {fit['seconds']:8.1f} s   (goal <= {fit['goal_s']:g} s; {fit['fits']} fits and "
                     f"the image fit{', --quick' if fit['quick'] else ''}; CPU {fit['cpu_s']:.1f} s, of which "
                     f"{fit['figures_cpu_s']:.1f} s in the figure workers)")
    return "\n".join(lines)


def _cpu_words(cpu: dict | None) -> str:
    cpu = cpu or {}
    return f"{cpu.get('model') or 'processor unknown'}, {cpu.get('simd') or 'vector extensions unknown'}"
