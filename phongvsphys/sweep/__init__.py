"""Sweeps: the error budget over many parameter points, locally or on a Dask cluster, and the atlas.

- :mod:`.spec`: the TOML spec and the points it generates (grid, Sobol, Halton);
- :mod:`.probes`: the probe scenes, built as ``mi.load_dict`` dictionaries;
- :mod:`.point`: one point's budget as one tidy record (what a worker runs);
- :mod:`.store`: the Parquet dataset, one file per point keyed by its hash;
- :mod:`.runner`: local worker processes or ``--scheduler`` (Dask), resume, progress;
- :mod:`.atlas`: heatmaps, line plots and sentences; :func:`atlas_section` for the report.
"""

from __future__ import annotations

from .spec import Spec, load_spec, parse_spec

__all__ = ["Spec", "load_spec", "parse_spec", "run_sweep", "write_atlas", "current_atlas", "atlas_section"]


def __getattr__(name):
    """Lazy exports: the runner (Dask) and the atlas (matplotlib) are imported when first used."""
    if name == "run_sweep":
        from .runner import run_sweep
        return run_sweep
    if name in ("write_atlas", "current_atlas", "atlas_section"):
        from . import atlas
        return getattr(atlas, name)
    raise AttributeError(f"module 'phongvsphys.sweep' has no attribute {name!r}")
