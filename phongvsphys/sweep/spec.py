"""A sweep's specification (TOML) and the points it generates.

A spec names a base scene and the axes to vary::

    title = "Rough gold and plastic"
    seed = 0                      # the budget's sample seed, and the scrambling of sobol/halton
    steps = "all"                 # or a list of chain steps whose figures are recorded

    [base]                        # a shipped probe and its fixed parameters ...
    probe = "sphere_on_floor"     # or "flat_patch" (see phongvsphys.sweep.probes)
    light = "point"
    size = 32
    spp = 16
    # ... or: scene = "scenes/metal_grazing.xml" (then only size and spp can be axes)

    [sampling]
    method = "grid"               # grid | sobol | halton
    points = 16                   # sobol / halton: how many points (a power of two for sobol)

    [axes]
    material = ["roughconductor", "roughplastic"]      # a list: these values
    alpha = {min = 0.05, max = 0.5, num = 3}           # a range: num values (grid) or sampled (qmc)

A grid is the Cartesian product of the axes; a low-discrepancy sample (``scipy.stats.qmc``,
scrambled with ``seed``) draws ``points`` points in the unit cube and maps each coordinate
onto its axis: a range linearly, a list by index. Every error is a one-line ``ValueError``
naming the key.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import tomllib
import warnings
from dataclasses import dataclass, field

import numpy as np

from ..errors import not_a_file
from .probes import LIGHTS, MATERIALS, PROBES, USED_BY, parameter_range

SAMPLING_METHODS = ("grid", "sobol", "halton")
#: Axes a scene file can have: the budget sets its film and sample count, nothing else.
SCENE_FILE_AXES = ("size", "spp")
INTEGER_PARAMETERS = ("size", "spp")
#: The most points a sweep may have (a grid's product of its axes, or a sample's ``points``).
MAX_POINTS = 100_000
#: Parameters whose values are names; the others are numbers. Name -> its choices (``None``: any).
NAME_PARAMETERS = {"material": MATERIALS, "light": LIGHTS, "conductor": None}
#: --quick: every point at this size and sample count.
QUICK = {"size": 16, "spp": 4}
#: The modules whose code computes a point's record (with all they import), and the ``phong``
#: plugin the budget renders with: a point is keyed by their source.
POINT_SOURCES = ("phongvsphys.sweep.point", "phongvsphys.plugins.phong")
TOP_LEVEL_KEYS = ("title", "seed", "steps", "base", "sampling", "axes")


@dataclass(frozen=True)
class Point:
    """One point of a sweep: ``index`` (its place in the spec's order), ``params`` (every
    parameter of the probe, or ``size``/``spp`` of a scene file), ``key`` (hash of the point,
    the scene, the steps, the seed and the package version)."""

    index: int
    params: dict
    key: str


@dataclass
class Spec:
    """A parsed sweep spec: ``title``, ``seed``, ``steps`` (tuple of chain step names),
    ``probe`` (name, or ``None``) or ``scene`` (absolute path of a scene file), ``base``
    (fixed parameters), ``axes`` (name -> list of values, or ``{"min", "max"}`` for a
    sampled range), ``method``, ``count`` (points of a qmc sample), ``path`` and ``text``
    (the file's contents)."""

    title: str
    seed: int
    steps: tuple
    probe: str | None
    scene: str | None
    base: dict
    axes: dict
    method: str
    count: int | None
    path: str = ""
    text: str = ""
    grid_values: dict = field(default_factory=dict)

    @property
    def unbalanced(self) -> str | None:
        """Why the sample is not as even as it could be (a Sobol sample whose size is not a
        power of two), in one line; ``None`` if it is."""
        if self.method == "sobol" and self.count & (self.count - 1):
            return (f"sampling.points = {self.count} is not a power of two: a Sobol sample is balanced "
                    f"(as even as it can be) at powers of two, e.g. {1 << (self.count.bit_length() - 1)} "
                    f"or {1 << self.count.bit_length()}")
        return None

    @property
    def axis_names(self) -> tuple:
        """The varied parameters, in the spec's order."""
        return tuple(self.axes)

    def scene_identity(self) -> dict:
        """What identifies the base scene in a point's key: the probe's name, or the scene
        file's path and the hash of its bytes (a changed file is a different scene)."""
        if self.probe is not None:
            return {"probe": self.probe}
        digest = hashlib.sha256()
        with open(self.scene, "rb") as f:  # in blocks: a scene file may be larger than memory
            for block in iter(lambda: f.read(1 << 20), b""):
                digest.update(block)
        return {"scene": self.scene, "sha256": digest.hexdigest()}

    def points(self, quick: bool = False) -> list:
        """The sweep's points (a list of :class:`Point`), in a fixed order. ``quick``: every
        point at :data:`QUICK`'s size and sample count (the axes ``size``/``spp`` dropped)."""
        from ..versions import source_hash

        # A point's record is computed by the budget's code: its source keys the point, so a
        # change of that code recomputes the points (the version number would not change).
        code = source_hash(*POINT_SOURCES)
        axes = {k: v for k, v in self.axes.items() if not (quick and k in QUICK)}
        rows = self._grid(axes) if self.method == "grid" else self._sample(axes)
        identity = self.scene_identity()
        points, seen = [], set()
        for row in rows:
            params = {**self.base, **row, **(QUICK if quick else {})}
            params = {k: (int(round(v)) if k in INTEGER_PARAMETERS and v is not None else v) for k, v in params.items()}
            key = point_key(identity, params, self.steps, self.seed, code)
            if key not in seen:  # a list axis sampled twice at the same value is one point
                seen.add(key)
                points.append(Point(len(points), params, key))
        return points

    def _grid(self, axes: dict) -> list:
        values = {k: (v if isinstance(v, list) else self.grid_values[k]) for k, v in axes.items()}
        return [dict(zip(values, combo)) for combo in itertools.product(*values.values())]

    def _sample(self, axes: dict) -> list:
        from scipy.stats import qmc

        if not axes:
            return [{}]
        engine = (qmc.Sobol if self.method == "sobol" else qmc.Halton)(d=len(axes), scramble=True, seed=self.seed)
        with warnings.catch_warnings():
            # SciPy warns, with its source line, that a Sobol sample is balanced only at a power
            # of two; the command says so in one line of its own (see :attr:`Spec.unbalanced`).
            warnings.filterwarnings("ignore", message="The balance properties of Sobol", category=UserWarning)
            unit = engine.random(self.count)
        rows = []
        for u in unit:
            row = {}
            for (name, axis), x in zip(axes.items(), u):
                if isinstance(axis, list):
                    row[name] = axis[min(int(x * len(axis)), len(axis) - 1)]
                else:
                    row[name] = float(axis["min"] + x * (axis["max"] - axis["min"]))
            rows.append(row)
        return rows


def point_key(scene_identity: dict, params: dict, steps, seed: int, version: str) -> str:
    """The hash that identifies a point's record: the scene, every parameter, the steps
    recorded, the seed and ``version``, the source hash of the code that computes it
    (:data:`POINT_SOURCES`: a change of that code recomputes)."""
    text = json.dumps({"scene": scene_identity, "params": params, "steps": list(steps), "seed": seed,
                       "version": version}, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def _number(value, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{key} must be a finite number, got {value!r}")
    return float(value)


def _check_value(name: str, value, key: str, probe: str | None) -> None:
    """A one-line ``ValueError`` naming ``key`` unless ``value`` suits the parameter ``name``
    of ``probe`` (``None``: a scene file): a name from its choices, or a finite number in its range."""
    if name in NAME_PARAMETERS:
        choices = NAME_PARAMETERS[name]
        if not isinstance(value, str) or (choices is not None and value not in choices):
            raise ValueError(f"{key} must be {'one of ' + ', '.join(choices) if choices else 'a name'}, "
                             f"got {value!r}")
        return
    number = _number(value, key)
    bounds = parameter_range(probe, name)
    if bounds is not None:
        low, high, open_low = bounds
        if number < low or number > high or (open_low and number == low):
            raise ValueError(f"{key}: {name} must be in {'(' if open_low else '['}{low}, {high}], got {value!r}")


def _axis(name: str, value, method: str, probe: str | None = None):
    """One axis of parameter ``name`` (of ``probe``; ``None``: a scene file): a non-empty list
    of values, or a range table ``{min, max[, num]}``; each value, and a range's bounds, in
    the parameter's range. Returns the axis and a grid's values (``None`` if sampled or listed)."""
    key = f"axes.{name}"
    if isinstance(value, list):
        if not value:
            raise ValueError(f"{key} is an empty list")
        kinds = {type(v) for v in value}
        if not (kinds <= {int, float} or kinds == {str}):
            raise ValueError(f"{key} must list numbers or strings (one kind), got {value!r}")
        if len(value) > MAX_POINTS:
            raise ValueError(f"{key} lists more than {MAX_POINTS} values")
        for item in value:
            _check_value(name, item, key, probe)
        return value, None
    if isinstance(value, dict) and name in NAME_PARAMETERS:
        raise ValueError(f"{key} is a name: list its values, e.g. {name} = [...]")
    if isinstance(value, dict):
        unknown = sorted(set(value) - {"min", "max", "num"})
        if unknown:
            raise ValueError(f"{key} has unknown key(s) {', '.join(unknown)}; a range has min, max, num")
        if "min" not in value or "max" not in value:
            raise ValueError(f"{key} needs min and max")
        low, high = _number(value["min"], f"{key}.min"), _number(value["max"], f"{key}.max")
        if not low <= high:
            raise ValueError(f"{key}.min ({low}) must not exceed {key}.max ({high})")
        _check_value(name, value["min"], f"{key}.min", probe)
        _check_value(name, value["max"], f"{key}.max", probe)
        if method == "grid":
            num = value.get("num")
            if isinstance(num, bool) or not isinstance(num, int) or num < 1:
                raise ValueError(f"{key}.num must be a positive integer on a grid, got {num!r}")
            if num > MAX_POINTS:  # before linspace allocates them
                raise ValueError(f"{key}.num must be at most {MAX_POINTS}, got {num}")
            return {"min": low, "max": high}, [float(x) for x in np.linspace(low, high, num)]
        return {"min": low, "max": high}, None
    raise ValueError(f"{key} must be a list of values or a {{min, max, num}} table, got {value!r}")


def parse_spec(text: str, path: str = "<spec>") -> Spec:
    """Parse a spec's TOML ``text`` (from ``path``, which relative scene paths are resolved
    against) into a :class:`Spec`; a one-line ``ValueError`` names the key that is wrong."""
    from ..error_budget import STEP_ALIASES, STEPS

    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path}: not valid TOML: {exc}") from None
    unknown = sorted(set(data) - set(TOP_LEVEL_KEYS))
    if unknown:
        raise ValueError(f"{path}: unknown key(s) {', '.join(unknown)}; a spec has {', '.join(TOP_LEVEL_KEYS)}")

    def fail(message: str):
        raise ValueError(f"{path}: {message}")

    title = data.get("title", os.path.splitext(os.path.basename(path))[0])
    if not isinstance(title, str):
        fail(f"title must be a string, got {title!r}")
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2 ** 31:
        fail(f"seed must be an integer in 0..2^31-1, got {seed!r}")
    chain_steps = tuple(STEPS)[1:]  # the lecture step is the start of the chain, not a change
    steps = data.get("steps", "all")
    if steps == "all":
        steps = chain_steps
    elif isinstance(steps, list) and steps and all(isinstance(s, str) for s in steps):
        steps = [STEP_ALIASES.get(s, s) for s in steps]  # "physical": the reference's old name
        bad = [s for s in steps if s not in chain_steps]
        if bad:
            fail(f"steps: unknown step(s) {', '.join(bad)}; steps: {', '.join(chain_steps)}")
        steps = tuple(s for s in chain_steps if s in steps)
    else:
        fail(f"steps must be \"all\" or a list of step names, got {steps!r}")

    base = data.get("base")
    if not isinstance(base, dict):
        fail("[base] is missing: it names probe = \"sphere_on_floor\" or scene = \"PATH\"")
    base = dict(base)
    probe, scene = base.pop("probe", None), base.pop("scene", None)
    if (probe is None) == (scene is None):
        fail("base needs exactly one of probe and scene")
    if probe is not None:
        if not isinstance(probe, str) or probe not in PROBES:
            fail(f"base.probe: unknown probe {probe!r}; probes: {', '.join(PROBES)}")
        defaults = PROBES[probe][1]
    else:
        if not isinstance(scene, str):
            fail(f"base.scene must be a path, got {scene!r}")
        scene = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(path)), scene))
        if not_a_file(scene, "scene file"):
            fail(f"base.scene: {not_a_file(scene, 'scene file')}")
        defaults = {k: None for k in SCENE_FILE_AXES}
    for name, value in base.items():
        if name not in defaults:
            fail(f"base.{name}: unknown parameter; parameters: {', '.join(defaults)}")
        if isinstance(value, (list, dict)):
            fail(f"base.{name} must be a single value (vary it under [axes])")
        try:
            _check_value(name, value, f"base.{name}", probe)
        except ValueError as exc:
            fail(str(exc))

    sampling = data.get("sampling", {})
    if not isinstance(sampling, dict):
        fail("[sampling] must be a table")
    unknown = sorted(set(sampling) - {"method", "points"})
    if unknown:
        fail(f"sampling has unknown key(s) {', '.join(unknown)}; it has method, points")
    method = sampling.get("method", "grid")
    if method not in SAMPLING_METHODS:
        fail(f"sampling.method must be one of {', '.join(SAMPLING_METHODS)}, got {method!r}")
    count = sampling.get("points")
    if method == "grid":
        if count is not None:
            fail("sampling.points applies to sobol and halton; a grid has the product of its axes")
    elif isinstance(count, bool) or not isinstance(count, int) or count < 1:
        fail(f"sampling.points must be a positive integer for {method}, got {count!r}")
    elif count > MAX_POINTS:
        fail(f"sampling.points must be at most {MAX_POINTS}, got {count}")

    raw_axes = data.get("axes", {})
    if not isinstance(raw_axes, dict) or not raw_axes:
        fail("[axes] is missing or empty: name at least one parameter to vary")
    axes, grid_values = {}, {}
    for name, value in raw_axes.items():
        if name not in defaults:
            allowed = ", ".join(defaults)
            fail(f"axes.{name}: unknown parameter; {'a scene file' if scene else probe} has {allowed}")
        if name in base:
            fail(f"axes.{name} is also fixed in [base]")
        try:
            axes[name], values = _axis(name, value, method, probe)
        except ValueError as exc:
            fail(str(exc))
        if values is not None:
            grid_values[name] = values
    if probe is not None:
        merged = {**defaults, **base}
        for name in axes:
            if name not in USED_BY:
                continue
            selector, users = USED_BY[name]
            chosen = axes[selector] if isinstance(axes.get(selector), list) else [merged[selector]]
            if not set(chosen) & set(users):
                fail(f"axes.{name}: {selector} {', '.join(map(str, chosen))} ignores {name} (every point would "
                     f"be the same); {name} applies to {selector} {', '.join(users)}")
    if method == "grid":
        # Counted from the axes, before any is built: a product beyond the limit is never listed.
        count_grid = math.prod(len(v) if isinstance(v, list) else len(grid_values[k]) for k, v in axes.items())
        if count_grid > MAX_POINTS:
            fail(f"the grid has more than {MAX_POINTS} points ({count_grid}); sample it with sobol or halton")
    spec = Spec(title=title, seed=seed, steps=steps, probe=probe, scene=scene, base={**defaults, **base}, axes=axes,
                method=method, count=count, path=path, text=text, grid_values=grid_values)
    return spec


def load_spec(path) -> Spec:
    """Read and parse the spec file at ``path`` (see :func:`parse_spec`)."""
    path = os.fspath(path)
    if not_a_file(path, "spec file"):
        raise ValueError(not_a_file(path, "spec file"))
    with open(path, "rb") as f:
        raw = f.read()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not UTF-8 text") from None
    return parse_spec(text, path)
