"""Fit the lecture's light constants to what Mitsuba renders, for two scenes of the suite.

``tests/test_scenes.py`` recomputes both fits; each scene states its result in its first
comment and in a ``<default>`` entry that Mitsuba does not use (the lecture side reads it).
Run from the repository root::

    python scenes/fit_lecture_constants.py attenuation scenes/point_light_distances.xml
    python scenes/fit_lecture_constants.py spot scenes/spot_falloff.xml

``--plot FILE`` (after the scene) also draws the curves with matplotlib: f_att = 1, 1/d^2 and
the fitted f_att over the depth range; OpenGL's and Mitsuba's spot factors over the cone.

**Distance attenuation** (``point_light_distances.xml``, default ``f_att = "c1,c2,c3"``): the lecture (after Foley et al., *Computer Graphics: Principles and Practice*, sec. 16.1.4)
calls 1/d^2 "realistic" but "hard to control" and uses f_att = 1/(c1 + c2 d + c3 d^2)
instead. Without constraints the fit is trivially exact (c1 = c2 = 0, c3 = 1), so it is made
with the constraints under which the lecture's form is used: c1 = 1 (OpenGL's default constant
term, which keeps f_att <= 1 next to the light) and c2, c3 >= 0 (glLight rejects negative
constants). What is minimised is the relative error of the denominator against d^2,
``(c1 + c2 d + c3 d^2 - d^2) / d^2 = 1/d^2 + c2/d + c3 - 1``, which is linear in (c2, c3): a
non-negative linear least-squares problem (scipy's ``nnls``), at evenly spaced distances.

**Spot exponent** (``spot_falloff.xml``, default ``spot_exponent = "e"``): OpenGL's spot factor
``(cos a)^e`` inside the cutoff cone (glLight, OpenGL 1.x fixed-function spec, sec. 2.14.1) against
Mitsuba's ``spot`` (1 inside ``beam_width``, linear in angle to 0 at ``cutoff_angle``), with the
same cutoff: ``e`` minimises the mean squared difference over directions evenly spaced in
solid angle inside the cone (evenly spaced in ``cos a``), within OpenGL's range 0..128
(golden-section search). Both falloffs and the fit are :mod:`phongvsphys.model.falloffs`'s:
the rule the lecture's renderer applies to every spot whose scene states no exponent.
"""

from __future__ import annotations

import sys

import numpy as np

#: Distances at which the attenuation fit is made, evenly spaced over the depth range.
FIT_SAMPLES = 201
#: Directions at which the spot fit is made, evenly spaced in cos(angle) inside the cone
#: (the package's rule: :data:`phongvsphys.model.falloffs.SPOT_FIT_SAMPLES`).
SPOT_FIT_SAMPLES = 401


def fit_inverse_square(d_min: float, d_max: float, samples: int = FIT_SAMPLES) -> tuple[float, float, float]:
    """``(c1, c2, c3)`` with c1 = 1 and c2, c3 >= 0 whose f_att best fits 1/d^2 (see module docstring).

    Parameters: ``d_min``, ``d_max``, the depth range (0 < d_min < d_max); ``samples``, how
    many evenly spaced distances the fit uses.
    """
    from scipy.optimize import nnls

    if not 0.0 < d_min < d_max:
        raise ValueError(f"the depth range must satisfy 0 < d_min < d_max, got {d_min}, {d_max}")
    d = np.linspace(d_min, d_max, samples)
    # Residual 1/d^2 + c2/d + c3 - 1: columns for (c2, c3), target 1 - 1/d^2.
    design = np.stack([1.0 / d, np.ones_like(d)], axis=1)
    (c2, c3), _ = nnls(design, 1.0 - 1.0 / d**2)
    return 1.0, float(c2), float(c3)


def lit_depth_range(scene) -> tuple[float, float]:
    """Distances from a scene's one point light to the nearest and farthest lit sphere points.

    Parameter ``scene``: a loaded ``mi.Scene`` (load it with ``optimize=False`` so that
    Mitsuba keeps the spheres apart) whose shapes are spheres and which has one ``point``
    emitter. A sphere of radius r whose centre is D from the light is lit from D - r (its
    nearest point) to sqrt(D^2 - r^2) (its terminator, where the light ray grazes it).
    """
    import mitsuba as mi

    points = [e for e in scene.emitters() if e.class_name() == "PointLight"]
    if len(points) != 1:
        raise ValueError(f"the scene must have exactly one point light, it has {len(points)}")
    light = np.asarray(mi.traverse(points[0])["position"], dtype=np.float64).reshape(3)
    nearest, farthest = [], []
    for shape in scene.shapes():
        if shape.class_name() != "Sphere":
            raise ValueError(f"shape '{shape.id()}' is a {shape.class_name()}, not a sphere")
        box = shape.bbox()
        centre = 0.5 * (np.asarray(box.min, dtype=np.float64) + np.asarray(box.max, dtype=np.float64)).reshape(3)
        radius = 0.5 * float(np.asarray(box.max, dtype=np.float64).reshape(-1)[0]
                             - np.asarray(box.min, dtype=np.float64).reshape(-1)[0])
        distance = float(np.linalg.norm(centre - light))
        nearest.append(distance - radius)
        farthest.append(np.sqrt(distance**2 - radius**2))
    return min(nearest), max(farthest)


def spot_falloffs(cutoff_deg: float, beam_width_deg: float, exponent: float, samples: int = SPOT_FIT_SAMPLES):
    """``(cos a, OpenGL's factor, Mitsuba's factor)`` as NumPy arrays, evenly spaced in cos a in the cone.

    Parameters: ``cutoff_deg``, the cone's half-angle (degrees, both lights); ``beam_width_deg``,
    Mitsuba's full-intensity half-angle (degrees); ``exponent``, OpenGL's ``e``; ``samples``.
    Needs a Mitsuba variant set (the falloffs are Dr.Jit functions of :mod:`phongvsphys.model`).
    """
    import math

    import mitsuba as mi
    from phongvsphys import model

    cos_angle = np.linspace(math.cos(math.radians(cutoff_deg)), 1.0, samples)
    opengl = model.spot_falloff_opengl(mi.Float(cos_angle), float(cutoff_deg), float(exponent))
    mitsuba = model.spot_falloff_mitsuba(mi.Float(cos_angle), math.radians(cutoff_deg), math.radians(beam_width_deg))
    return cos_angle, np.asarray(opengl, dtype=np.float64), np.asarray(mitsuba, dtype=np.float64)


def spot_mean_squared_difference(cutoff_deg: float, beam_width_deg: float, exponent: float) -> float:
    """Mean over the cone of (OpenGL's factor - Mitsuba's factor)^2; parameters as :func:`spot_falloffs`
    (:meth:`phongvsphys.model.MitsubaSpotFalloff.mean_squared_difference`)."""
    from phongvsphys import model

    return model.MitsubaSpotFalloff(beam_width_deg).mean_squared_difference(cutoff_deg, exponent, SPOT_FIT_SAMPLES)


def fit_spot_exponent(cutoff_deg: float, beam_width_deg: float) -> float:
    """OpenGL's spot exponent ``e`` (0..128) closest to Mitsuba's falloff (see module docstring):
    the package's one rule, :meth:`phongvsphys.model.MitsubaSpotFalloff.lecture_exponent`.

    Parameters: ``cutoff_deg`` (0 < cutoff <= 90: OpenGL's range) and ``beam_width_deg``
    (0 <= beam_width < cutoff), Mitsuba's ``cutoff_angle`` and ``beam_width`` in degrees.
    """
    from phongvsphys import model

    if not 0.0 <= beam_width_deg < cutoff_deg <= 90.0:
        raise ValueError(f"need 0 <= beam_width < cutoff <= 90 degrees, got {beam_width_deg}, {cutoff_deg}")
    return model.MitsubaSpotFalloff(beam_width_deg).lecture_exponent(cutoff_deg)


def the_spot(scene) -> tuple[float, float]:
    """``(cutoff_angle, beam_width)`` in degrees of a loaded scene's one ``spot`` emitter.

    Parameter ``scene``: a loaded ``mi.Scene``. Read as :func:`phongvsphys.hack.lights_from_scene`
    reads them (Mitsuba's traversed parameters, in degrees).
    """
    import mitsuba as mi

    spots = [e for e in scene.emitters() if e.class_name() == "SpotLight"]
    if len(spots) != 1:
        raise ValueError(f"the scene must have exactly one spot light, it has {len(spots)}")
    params = mi.traverse(spots[0])
    return tuple(float(np.asarray(params[name]).reshape(-1)[0]) for name in ("cutoff_angle", "beam_width"))


def attenuation_curves(d_min: float, d_max: float, constants, samples: int = FIT_SAMPLES):
    """The three curves to compare over the depth range, as NumPy arrays.

    Parameters: ``d_min``, ``d_max``, the depth range; ``constants``, the fitted (c1, c2, c3);
    ``samples``. Returns ``(d, f_att = 1, 1/d^2, fitted f_att)``: the lecture's default for a
    Mitsuba light (no constants), the physical law, and the fit. Needs a vectorised Mitsuba
    variant (the attenuation is :func:`phongvsphys.model.distance_attenuation`).
    """
    import mitsuba as mi
    from phongvsphys import model

    d = np.linspace(d_min, d_max, samples)

    def f_att(c1, c2, c3):
        return np.asarray(model.distance_attenuation(mi.Float(d), c1, c2, c3), dtype=np.float64)

    return d, f_att(1.0, 0.0, 0.0), f_att(0.0, 0.0, 1.0), f_att(*constants)


def _plot(path, title: str, x, curves: dict, xlabel: str, ylabel: str, log: bool) -> None:
    """Write ``curves`` (label -> y over ``x``) as one matplotlib figure to ``path`` (SVG, PNG, ...)."""
    import matplotlib
    matplotlib.use("Agg")  # files only, no display
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(figsize=(5.5, 3.5))
    for label, y in curves.items():
        axes.plot(x, y, label=label)
    if log:
        axes.set_yscale("log")
    axes.set(title=title, xlabel=xlabel, ylabel=ylabel)
    axes.legend()
    figure.tight_layout()
    figure.savefig(path)
    plt.close(figure)


def _attenuation_main(scene, plot=None) -> None:
    """Print the depth range, the fitted constants and the fit's error for ``scene``; plot to ``plot``."""
    d_min, d_max = lit_depth_range(scene)
    constants = fit_inverse_square(d_min, d_max)
    d, unattenuated, inverse_square, fitted = attenuation_curves(d_min, d_max, constants)
    relative = fitted / inverse_square - 1.0
    close = d[np.abs(relative) <= 0.01]
    c1, c2, c3 = constants
    print(f"depth range d = {d_min:.4f} .. {d_max:.4f}")
    print(f"c1 = {c1:.4g}, c2 = {c2:.4g}, c3 = {c3:.4g}   (f_att default: \"{c1:.4g},{c2:.4g},{c3:.4g}\")")
    print(f"f_att / (1/d^2) - 1: {relative[0]:+.1%} at d_min, {relative[-1]:+.1%} at d_max, "
          f"|.| <= 1% for d in {close.min():.2f} .. {close.max():.2f}")
    if plot:
        _plot(plot, "distance attenuation over the scene's depth range", d,
              {"f_att = 1 (lecture default)": unattenuated, "1/d^2 (physical)": inverse_square,
               f"f_att fitted: 1/({c1:.4g} + {c2:.4g} d + {c3:.4g} d^2)": fitted},
              "distance d", "attenuation", log=True)


def _spot_main(scene, plot=None) -> None:
    """Print the spot's angles, the fitted exponent and the fit's error for ``scene``; plot to ``plot``."""
    cutoff, beam_width = the_spot(scene)
    exponent = fit_spot_exponent(cutoff, beam_width)
    cos_angle, opengl, mitsuba = spot_falloffs(cutoff, beam_width, exponent)
    print(f"cutoff {cutoff:.4g} deg, beam_width {beam_width:.4g} deg")
    print(f"e = {exponent:.4g}   (spot_exponent default: \"{exponent:.4g}\")")
    print(f"rms difference {np.sqrt(np.mean((opengl - mitsuba) ** 2)):.4f}, largest {np.abs(opengl - mitsuba).max():.4f} "
          f"(OpenGL's factor at the cutoff: {opengl[0]:.4f}, Mitsuba's 0)")
    if plot:
        _plot(plot, "spot falloff inside the cone", np.degrees(np.arccos(np.clip(cos_angle, -1.0, 1.0))),
              {f"OpenGL (cos a)^{exponent:.4g}": opengl, f"Mitsuba: beam {beam_width:.3g}, cutoff {cutoff:.3g} deg": mitsuba},
              "angle from the axis a (degrees)", "spot factor", log=False)


def main(argv: list[str]) -> None:
    """``attenuation|spot SCENE.xml [--plot FILE]``: print that fit for the scene file, optionally plot it."""
    fits = {"attenuation": _attenuation_main, "spot": _spot_main}
    plot = None
    if len(argv) == 4 and argv[2] == "--plot":
        argv, plot = argv[:2], argv[3]
    if len(argv) != 2 or argv[0] not in fits:
        raise SystemExit("usage: python scenes/fit_lecture_constants.py {attenuation|spot} SCENE.xml [--plot FILE]")
    import phongvsphys  # first: it picks a libLLVM that does not abort drjit
    phongvsphys.set_variant()  # the best available vectorised variant: the falloffs take arrays
    import mitsuba as mi

    fits[argv[0]](mi.load_file(argv[1], optimize=False), plot)


if __name__ == "__main__":
    main(sys.argv[1:])
