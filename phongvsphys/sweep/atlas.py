"""The atlas of a sweep: where in parameter space the lecture's model diverges, and why.

From a sweep's dataset (:mod:`.store`) and its ``sweep.json``, :func:`write_atlas` draws

- per pair of numeric axes, a heatmap panel set: the total difference between the lecture's
  image and the physical reference (CIEDE2000 over object pixels, raw and exposure-matched)
  and each evaluator factor's Shapley share of the lecture-to-``phong_direct`` difference;
- per numeric axis, a line plot of the total difference, with the noise floor (the
  reference against a reseeded reference) drawn;

one set per combination of the categorical axes (a gold and a plastic are never averaged
together); values of the other axes are averaged. Each map gets a sentence generated from
its figures. Files: ``DIR/atlas/*.png`` + ``.svg``, the rows behind them in
``DIR/atlas/points.parquet``, and ``DIR/atlas/atlas.json`` (what :func:`atlas_section`
returns to the report).
"""

from __future__ import annotations

import itertools
import json
import os
import shutil
import tempfile

import numpy as np

from .store import ATLAS_DRAWINGS, MANIFEST, PointStore

#: An axis with more distinct values than this is binned into :data:`BINS` equal-width bins.
MAX_LEVELS = 8
BINS = 6
#: A Shapley share below this everywhere on a map gets no panel (the caption names it).
NEGLIGIBLE_SHARE = 0.01
#: The report's table shows at most this many points.
TABLE_ROWS = 200
TOTALS = (("total.ciede2000", "CIEDE2000, raw"), ("total.ciede2000_matched", "CIEDE2000, exposure-matched"))


def _fmt(value) -> str:
    return f"{value:.3g}" if isinstance(value, (int, float)) else str(value)


def _is_numeric(values) -> bool:
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)


def _levels(values, dimensions: int = 1):
    """The levels an axis is drawn at, and each value's level.

    ``values``: the axis' value at each point; ``dimensions``: 2 for a map (its cells share
    the points), 1 for a line. A grid axis keeps its distinct values; an axis with more than
    :data:`MAX_LEVELS` (a Sobol or Halton sample) is cut into equal-width bins, labelled by
    their centres, few enough that a cell holds about two points or more (at most :data:`BINS`).
    """
    values = np.asarray(values, dtype=float)
    distinct = np.unique(values)
    if len(distinct) <= MAX_LEVELS:
        return distinct, np.searchsorted(distinct, values)
    bins = int(np.clip((len(values) / 2) ** (1 / dimensions), 2, BINS))
    edges = np.linspace(distinct[0], distinct[-1], bins + 1)
    index = np.clip(np.digitize(values, edges[1:-1]), 0, bins - 1)
    return 0.5 * (edges[:-1] + edges[1:]), index


def _cell_means(values, *indices, shape):
    """Mean of ``values`` per cell given by the level ``indices``; NaN in an empty cell."""
    total, count = np.zeros(shape), np.zeros(shape)
    values = np.asarray([np.nan if v is None else v for v in values], dtype=float)
    keep = np.isfinite(values)
    cell = tuple(np.asarray(i)[keep] for i in indices)
    np.add.at(total, cell, values[keep])
    np.add.at(count, cell, 1)
    with np.errstate(invalid="ignore"):
        return np.where(count > 0, total / np.maximum(count, 1), np.nan)


def _facets(rows, categorical):
    """(label, rows) for each combination of the categorical axes' values present."""
    if not categorical:
        return [("all points", rows)]
    groups = {}
    for row in rows:
        groups.setdefault(tuple(row[a] for a in categorical), []).append(row)
    return [(", ".join(f"{a} = {v}" for a, v in zip(categorical, combo)), members)
            for combo, members in sorted(groups.items())]


def _factors(rows) -> list:
    return sorted({k.split(".", 1)[1] for r in rows for k in r if k.startswith("shapley.") and k != "shapley.total"})


def _slug(text: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in text).strip("_")


def _heatmap(facet, rows, x, y, stem):
    """One pair of axes for one facet: panels, files, sentence."""
    import matplotlib.pyplot as plt

    from ..plots import save_figure

    xs, xi = _levels([r[x] for r in rows], 2)
    ys, yi = _levels([r[y] for r in rows], 2)
    shape = (len(ys), len(xs))
    maps = [(label, _cell_means([r.get(col) for r in rows], yi, xi, shape=shape), "magma")
            for col, label in TOTALS]
    shares, omitted = {}, []
    for factor in _factors(rows):
        grid = _cell_means([r.get(f"shapley.{factor}") for r in rows], yi, xi, shape=shape)
        if np.nanmax(np.abs(grid), initial=0.0) < NEGLIGIBLE_SHARE:
            omitted.append(factor)
            continue
        shares[factor] = grid
        maps.append((f"Shapley share: {factor.replace('_', ' ')}", grid, "viridis"))
    columns = min(3, len(maps))
    rows_of_panels = -(-len(maps) // columns)
    fig, axes = plt.subplots(rows_of_panels, columns, figsize=(3.4 * columns, 2.9 * rows_of_panels), squeeze=False,
                             layout="constrained")
    for ax, (label, grid, cmap) in zip(axes.flat, maps):
        share = label.startswith("Shapley")
        # Shares on one scale from 0 to 1 (100%), widened where factors counteract (a share
        # below 0 or above 1 is possible: the Shapley value of a non-monotone game).
        image = ax.imshow(grid, origin="lower", aspect="auto", cmap=cmap,
                          vmin=min(0.0, np.nanmin(grid)) if share else None,
                          vmax=max(1.0, np.nanmax(grid)) if share else None)
        ax.set_xticks(range(len(xs)), [_fmt(v) for v in xs], fontsize=7)
        ax.set_yticks(range(len(ys)), [_fmt(v) for v in ys], fontsize=7)
        ax.set_xlabel(x, fontsize=8)
        ax.set_ylabel(y, fontsize=8)
        ax.set_title(label, fontsize=8)
        fig.colorbar(image, ax=ax)
        if grid.size <= MAX_LEVELS ** 2:  # small maps: the figure in each cell, to be read, not guessed
            low, high = image.get_clim()
            for (j, i), value in np.ndenumerate(grid):
                if np.isfinite(value):
                    dark = (value - low) / (high - low) < 0.6 if high > low else True  # both maps are dark at 0
                    ax.text(i, j, f"{100 * value:.0f}%" if share else _fmt(value), ha="center", va="center",
                            fontsize=6, color="white" if dark else "black")
    for ax in list(axes.flat)[len(maps):]:
        ax.axis("off")
    fig.suptitle(f"{facet}: lecture vs physical reference over object pixels", fontsize=9)
    paths = save_figure(fig, stem)
    sentence = _heatmap_sentence(facet, x, xs, y, ys, maps[0][1], maps[1][1], shares)
    caption = (f"{facet}: total CIEDE2000 over object pixels (lecture's image vs the physical reference, raw and "
               f"exposure-matched) and each factor's Shapley share of the lecture-to-phong_direct difference, "
               f"over {x} and {y}, averaged over the other axes (shares add up to 100%; one can be "
               f"negative, or above 100%, where factors counteract)"
               + (f"; factors with no share anywhere: {', '.join(omitted)}" if omitted else "") + ".")
    return paths, sentence, caption


def _heatmap_sentence(facet, x, xs, y, ys, raw, matched, shares) -> str:
    """The map in words: the range of the total difference, where it is largest, and the
    factor with the largest average share with the region where it is more than half."""
    if not np.isfinite(matched).any():
        return f"{facet}: no exposure-matched figure (black images)."
    j, i = np.unravel_index(np.nanargmax(matched), matched.shape)
    text = (f"{facet}: the lecture's image differs from the physical reference by CIEDE2000 "
            f"{_fmt(np.nanmin(matched))} to {_fmt(np.nanmax(matched))} exposure-matched "
            f"({_fmt(np.nanmin(raw))} to {_fmt(np.nanmax(raw))} raw), most at {x} = {_fmt(xs[i])}, "
            f"{y} = {_fmt(ys[j])}")
    if shares:
        factor, grid = max(shares.items(), key=lambda kv: np.nanmean(kv[1]))
        text += (f". {factor.replace('_', ' ').capitalize()} is the largest Shapley share on average "
                 f"({100 * np.nanmean(grid):.0f}%)")
        over = np.argwhere(grid > 0.5)
        if len(over) == 0:
            text += ", but is more than half of the difference nowhere"
        elif len(over) == np.isfinite(grid).sum():
            text += " and more than half of the difference everywhere on this map"
        else:
            (y0, x0), (y1, x1) = over.min(axis=0), over.max(axis=0)
            text += (f"; it is more than half of the difference in {len(over)} of {np.isfinite(grid).sum()} cells, "
                     f"{_span(x, xs, x0, x1)} and {_span(y, ys, y0, y1)}")
    return text + "."


def _span(axis, levels, first, last) -> str:
    """Where on ``axis`` a region of cells lies, in words."""
    if first == last:
        return f"at {axis} = {_fmt(levels[first])}"
    return f"with {axis} from {_fmt(levels[first])} to {_fmt(levels[last])}"


def _line(facets, x, stem):
    """One numeric axis: the total difference per facet, raw and matched, with the noise floor."""
    import matplotlib.pyplot as plt

    from ..plots import save_figure

    fig, axes = plt.subplots(1, 2, figsize=(8.5, 3.2), layout="constrained")
    sentences = []
    for colour, (facet, rows) in zip(itertools.cycle(plt.rcParams["axes.prop_cycle"].by_key()["color"]), facets):
        xs, xi = _levels([r[x] for r in rows])
        floor = _cell_means([r.get("noise.ciede2000") for r in rows], xi, shape=(len(xs),))
        curves = [_cell_means([r.get(col) for r in rows], xi, shape=(len(xs),)) for col, _ in TOTALS]
        for ax, curve, (_, label) in zip(axes, curves, TOTALS):
            ax.plot(xs, curve, "o-", color=colour, label=facet)
            ax.plot(xs, floor, "--", color=colour, linewidth=1, label=f"{facet}: noise floor")
            ax.set_title(label, fontsize=9)
            ax.set_xlabel(x)
            ax.set_ylabel("CIEDE2000 over object pixels")
        sentences.append(_line_sentence(facet, x, xs, curves[0], curves[1], floor))
    axes[1].legend(fontsize=6)
    paths = save_figure(fig, stem)
    caption = (f"Total CIEDE2000 over object pixels against {x} (lecture's image vs the physical reference; "
               f"mean over the other axes), raw and exposure-matched; dashed: the noise floor.")
    return paths, " ".join(sentences), caption


def _line_sentence(facet, x, xs, raw, matched, floor) -> str:
    finite = np.isfinite(matched)
    if not finite.any():
        return f"{facet}: no exposure-matched figure along {x}."
    first, last = np.flatnonzero(finite)[[0, -1]]
    below = [xs[k] for k in np.flatnonzero(finite & np.isfinite(floor) & (matched <= floor))]
    noise = (f"below the noise floor at {x} = {', '.join(_fmt(v) for v in below)}" if below
             else f"above the noise floor ({_fmt(np.nanmax(floor))} at most) everywhere")
    return (f"{facet}: as {x} goes from {_fmt(xs[first])} to {_fmt(xs[last])}, the exposure-matched CIEDE2000 goes "
            f"from {_fmt(matched[first])} to {_fmt(matched[last])} (raw {_fmt(raw[first])} to {_fmt(raw[last])}), "
            f"{noise}.")


def _table(rows, axes) -> dict:
    columns = ["index", *axes, "status", "total.ciede2000", "total.ciede2000_matched", "noise.ciede2000",
               "largest share", "validation.passed", "error"]
    out = []
    for row in rows[:TABLE_ROWS]:
        factors = {k.split(".", 1)[1]: v for k, v in row.items()
                   if k.startswith("shapley.") and k != "shapley.total" and v is not None}
        largest = max(factors.items(), key=lambda kv: kv[1]) if factors else None
        cells = {**row, "largest share": f"{largest[0]} ({100 * largest[1]:.0f}%)" if largest else None}
        out.append([cells.get(c) for c in columns])
    return {"columns": columns, "rows": out, "shown": len(out), "total": len(rows)}


def write_atlas(directory) -> dict:
    """Draw the atlas of the sweep in ``directory`` (a sweep's ``--out``) and return its entry
    (also written to ``DIR/atlas/atlas.json``): ``title``, ``figures`` (``kind``, ``png``,
    ``svg`` relative to ``directory``, ``sentence``, ``caption``), ``sentences``, ``table``,
    ``data`` (the Parquet file of the rows), ``points``, ``failed``, ``validation_failed``.

    It is drawn in a folder beside ``atlas/`` and swapped in whole at the end, so an interrupt
    or a full disk midway leaves the previous atlas as it was (``report`` redraws a stale one).
    """
    store = PointStore(directory)
    manifest = store.manifest()
    if manifest is None:
        raise ValueError(f"{store.directory} holds no sweep ({MANIFEST} is missing)")
    atlas_dir = os.path.join(store.directory, "atlas")
    for left in os.listdir(store.directory):  # what a killed drawing left behind
        if left.startswith(ATLAS_DRAWINGS):
            shutil.rmtree(os.path.join(store.directory, left), ignore_errors=True)
    drawing = tempfile.mkdtemp(prefix=ATLAS_DRAWINGS[0], dir=store.directory)  # hidden: no sweep looks in it
    try:
        entry = _draw_atlas(store, manifest, drawing)
        entry["code"] = _atlas_code()
        with open(os.path.join(drawing, "atlas.json"), "w") as f:
            json.dump(entry, f, indent=1, default=str)
        _swap_folder(drawing, atlas_dir)
    except BaseException:
        shutil.rmtree(drawing, ignore_errors=True)
        raise
    return entry


def _swap_folder(new: str, target: str) -> None:
    """Put the folder ``new`` in the place of ``target`` (if any), whole: renames only."""
    old = None
    if os.path.lexists(target):
        old = tempfile.mkdtemp(prefix=ATLAS_DRAWINGS[1], dir=os.path.dirname(target))
        os.rmdir(old)
        os.rename(target, old)
    try:
        os.rename(new, target)
    except BaseException:
        if old is not None:
            os.rename(old, target)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _draw_atlas(store, manifest, atlas_dir: str) -> dict:
    """The atlas's figures and points drawn into ``atlas_dir``; its entry, with paths as they
    will be once ``atlas_dir`` is the sweep's ``atlas/`` folder."""
    import pyarrow.parquet as pq

    table = store.table(manifest["keys"])
    pq.write_table(table, os.path.join(atlas_dir, "points.parquet"))
    rows = table.to_pylist()
    ok = [r for r in rows if r.get("status") == "ok"]
    varied = [a for a in manifest["axes"] if len({r.get(a) for r in ok}) > 1]
    numeric = [a for a in varied if _is_numeric([r[a] for r in ok])]
    categorical = [a for a in varied if a not in numeric]
    facets = _facets(ok, categorical)
    figures = []

    def add(kind, result):
        paths, sentence, caption = result
        png, svg = (os.path.join("atlas", os.path.relpath(p, atlas_dir)) for p in paths)
        figures.append({"kind": kind, "png": png, "svg": svg, "sentence": sentence, "caption": caption})

    for x, y in itertools.combinations(numeric, 2):
        for facet, members in facets:
            add("heatmap", _heatmap(facet, members, x, y, os.path.join(atlas_dir, _slug(f"map_{facet}_{x}_{y}"))))
    for x in numeric:
        add("line", _line(facets, x, os.path.join(atlas_dir, _slug(f"line_{x}"))))
    failed = len(rows) - len(ok)
    sentences = [f["sentence"] for f in figures]
    missing = len(manifest["keys"]) - len(rows)
    if missing:
        sentences.append(f"{missing} of {len(manifest['keys'])} points are not computed yet (rerun the sweep).")
    if failed:
        sentences.append(f"{failed} point(s) failed; the table gives each one's error.")
    invalid = sum(1 for r in ok if not r.get("validation.passed"))
    if invalid:
        sentences.append(f"VALIDATION FAILED at {invalid} point(s): there the hack differs from Mitsuba's direct "
                         f"lighting by more than noise, and the chain's attribution is not to be trusted.")
    return {"title": manifest["title"], "figures": figures, "sentences": sentences,
            "table": _table(rows, manifest["axes"]), "data": os.path.join("atlas", "points.parquet"),
            "points": len(rows), "failed": failed, "validation_failed": invalid}


def _sweep_dirs(out_dir) -> list:
    found = []
    for root, dirs, files in os.walk(out_dir):
        dirs[:] = sorted(d for d in dirs if d not in ("points", "atlas") and not d.startswith("."))
        if MANIFEST in files:
            found.append(root)
    return found


def _plain_path(value) -> bool:
    """Whether ``value`` is a relative path inside the sweep's folder (a link the page can make)."""
    return (isinstance(value, str) and bool(value) and not os.path.isabs(value)
            and all(part not in ("", ".", "..") for part in value.replace(os.sep, "/").split("/")))


def _valid_entry(entry) -> bool:
    """Whether ``entry`` (a parsed ``atlas.json``) is what :func:`write_atlas` writes, as far as
    the report reads it."""
    def texts(values):
        return isinstance(values, list) and all(isinstance(v, str) for v in values)

    def count(value):
        return isinstance(value, int) and not isinstance(value, bool) and value >= 0

    return (isinstance(entry, dict) and isinstance(entry.get("title"), str) and texts(entry.get("sentences"))
            and isinstance(entry.get("figures"), list)
            and all(isinstance(f, dict) and _plain_path(f.get("png")) and _plain_path(f.get("svg"))
                    and isinstance(f.get("sentence"), str) and isinstance(f.get("caption"), str)
                    for f in entry["figures"])
            and _plain_path(entry.get("data")) and isinstance(entry.get("table"), dict)
            and texts(entry["table"].get("columns")) and isinstance(entry["table"].get("rows"), list)
            and all(count(entry.get(k)) for k in ("points", "failed", "validation_failed")))


def _atlas_code() -> str:
    """A digest of the code that draws an atlas (this module and what it imports)."""
    from ..versions import source_hash

    return source_hash(__name__)


def current_atlas(directory) -> dict | None:
    """The atlas entry of the sweep in ``directory`` if its ``atlas.json`` is whole, newer than
    the sweep's data and drawn by this code; else ``None`` (it is to be drawn again)."""
    atlas_json = os.path.join(directory, "atlas", "atlas.json")
    points_dir = os.path.join(directory, "points")
    newest = max([os.path.getmtime(os.path.join(directory, MANIFEST))]
                 + [os.path.getmtime(os.path.join(points_dir, p)) for p in os.listdir(points_dir)]
                 if os.path.isdir(points_dir) else [0.0])
    if os.path.isfile(atlas_json) and os.path.getmtime(atlas_json) >= newest:
        try:
            with open(atlas_json, encoding="utf-8") as f:
                entry = json.load(f)
        except (OSError, UnicodeDecodeError, ValueError):
            entry = None
        if _valid_entry(entry) and entry.get("code") == _atlas_code():
            return entry
    return None


def _entry(directory) -> dict:
    """The atlas entry of the sweep in ``directory``: :func:`current_atlas`, else drawn again
    (:func:`write_atlas`; a damaged or stale atlas is the sweep's own output)."""
    return current_atlas(directory) or write_atlas(directory)


def atlas_section(out_dir, notes: list | None = None) -> list:
    """The report's "Atlas" section: one entry per sweep found under ``out_dir`` (the report's
    output folder), as :func:`write_atlas` returns it, with the figures' and data's paths
    made relative to ``out_dir``. An atlas older than its sweep's data, drawn by other code,
    or damaged, is redrawn. A sweep that cannot be read (a damaged ``sweep.json``) is left out, with a
    one-line note appended to ``notes`` (a list; ``None``: the error is raised instead)."""
    import pyarrow as pa

    out_dir = os.path.abspath(os.fspath(out_dir))
    entries = []
    for directory in _sweep_dirs(out_dir):
        prefix = os.path.relpath(directory, out_dir)
        try:
            entry = _entry(directory)
        except (ValueError, OSError, TypeError, KeyError, pa.ArrowException) as exc:
            if notes is None:
                raise
            notes.append(f"the sweep in {prefix} could not be read: {type(exc).__name__}: "
                         f"{' '.join(str(exc).split())}"[:500])
            continue
        for figure in entry["figures"]:
            figure["png"], figure["svg"] = (os.path.normpath(os.path.join(prefix, figure[k])) for k in ("png", "svg"))
        entry["data"] = os.path.normpath(os.path.join(prefix, entry["data"]))
        entry["directory"] = prefix
        entries.append(entry)
    return entries
