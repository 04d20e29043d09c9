"""How much memory a render needs, and how much this process can still have.

A render that runs out of memory inside Dr.Jit is a segmentation fault, not an error: the
commands check first (:func:`phongvsphys.commands.render.check_memory`), and the report
starts its helper process only where two budgets fit at once
(:func:`phongvsphys.report_jobs.fits_twice`).
"""

from __future__ import annotations

import os

#: Memory a render takes per primary ray, with a margin: the peak address space (VmPeak) of
#: ``render --spp 2`` at 2048 px less that at 256 px, over the rays added. The hack's steps
#: keep a G-buffer of every ray (218 B on lecture_point, 366 B on textured_phong, 183 B on
#: cornell_box); Mitsuba's (phong_direct, indirect, physical) about 15 B.
HACK_BYTES_PER_RAY, MITSUBA_BYTES_PER_RAY = 400, 32


def _kib_field(path: str, key: str) -> int | None:
    """The figure ``KEY: N kB`` of a ``/proc`` file in bytes, or ``None``."""
    try:
        with open(path, encoding="ascii") as f:
            for line in f:
                if line.startswith(key + ":"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def _cgroup_room() -> int | None:
    """What the process's cgroup (v2) may still allocate: ``memory.max`` less ``memory.current``."""
    try:
        with open("/proc/self/cgroup", encoding="ascii") as f:
            group = next(line.split(":", 2)[2].strip() for line in f if line.startswith("0::"))
        folder = os.path.join("/sys/fs/cgroup", group.lstrip("/"))
        with open(os.path.join(folder, "memory.max"), encoding="ascii") as f:
            limit = f.read().strip()
        with open(os.path.join(folder, "memory.current"), encoding="ascii") as f:
            used = int(f.read().strip())
    except (OSError, ValueError, StopIteration, IndexError):
        return None
    return None if limit == "max" else int(limit) - used


def available_memory() -> int | None:
    """Bytes this process can still allocate, or ``None`` if nothing says: the least of the
    system's ``MemAvailable``, the address-space limit (``RLIMIT_AS``, e.g. ``ulimit -v``)
    less what the process maps already, and its cgroup's room (:func:`_cgroup_room`)."""
    figures = [_kib_field("/proc/meminfo", "MemAvailable"), _cgroup_room()]
    try:
        import resource

        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
        if soft != resource.RLIM_INFINITY:
            figures.append(soft - (_kib_field("/proc/self/status", "VmSize") or 0))
    except (ImportError, OSError, ValueError):
        pass
    figures = [f for f in figures if f is not None]
    return max(0, min(figures)) if figures else None


def resident_bytes() -> int | None:
    """This process's resident set (``VmRSS``) in bytes, or ``None`` where ``/proc`` does not say."""
    return _kib_field("/proc/self/status", "VmRSS")


def room_for(needed: int, margin: float = 2.0) -> bool:
    """Whether this process can still allocate ``margin`` x ``needed`` bytes (:func:`available_memory`);
    ``True`` when nothing says otherwise."""
    room = available_memory()
    return room is None or room >= margin * needed
