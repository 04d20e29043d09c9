"""The probe scenes of a sweep, built in code as ``mi.load_dict`` dictionaries.

A probe is a small scene whose parameters are the axes of a sweep, lit by one light at a
given distance and elevation under a dim uniform sky, seen from a camera at a given
elevation. :func:`sphere_on_floor`: a unit sphere of the probed material resting on a grey
diffuse floor (every incidence angle in one image); :func:`flat_patch`: a flat square of the
probed material seen at one incidence angle. The light's strength is scaled with the square of its distance so that the
irradiance at the sphere's centre stays the same along a distance axis: what changes with
distance is then the shape of the falloff (the lecture's f_att against 1/d^2), not the
overall brightness.
"""

from __future__ import annotations

import math

#: Parameters of :func:`sphere_on_floor` and their defaults (a spec's ``[base]`` table
#: overrides them, an axis varies them).
SPHERE_ON_FLOOR = {
    "material": "phong",        # phong | roughconductor | roughplastic
    "k_d": 0.5,                 # diffuse reflectance (phong, roughplastic), grey
    "k_s": 0.3,                 # specular reflectance (phong), grey
    "n": 30.0,                  # Phong exponent (phong)
    "alpha": 0.2,               # GGX roughness (roughconductor, roughplastic)
    "conductor": "Au",          # Mitsuba's measured conductor preset (roughconductor)
    "ior": 1.5,                 # interior index of refraction (roughplastic)
    "light": "point",           # point | spot | area
    "light_distance": 4.0,      # from the sphere's centre, in sphere radii
    "light_elevation": 45.0,    # degrees above the horizon
    "light_azimuth": 50.0,      # degrees around the vertical from the camera's side (180: opposite it)
    "light_size": 0.5,          # side of the square area light
    "spot_cutoff": 30.0,        # degrees, spot light's cutoff angle
    "irradiance": 3.0,          # at the sphere's centre, facing the light (W m^-2)
    "ambient": 0.05,            # radiance of the uniform sky
    "view_elevation": 20.0,     # camera elevation above the horizon, degrees
    "size": 32,                 # square film side, pixels
    "spp": 16,                  # samples per pixel
}
MATERIALS = ("phong", "roughconductor", "roughplastic")
LIGHTS = ("point", "spot", "area")
#: The range of each numeric parameter: (low, high, whether low itself is excluded). The
#: probes check a point's values against it; a spec's values are checked against it up front.
RANGES = {
    "k_d": (0, 1, False), "k_s": (0, 1, False), "n": (0, 1e5, True), "alpha": (0, 1, True), "ior": (1, 4, True),
    "light_distance": (1.05, 1e3, False),  # outside the unit sphere
    "light_elevation": (-10, 90, False), "light_azimuth": (-360, 360, False), "light_size": (0, 10, True),
    "spot_cutoff": (0, 90, True), "irradiance": (0, 1e6, False), "ambient": (0, 1e3, False),
    "view_elevation": (0, 89.9, False), "size": (4, 4096, False), "spp": (1, 1 << 16, False),
}
#: Ranges that differ on one probe: probe -> {parameter: range}.
PROBE_RANGES = {"flat_patch": {"light_elevation": (0, 90, True)}}  # a light below the patch lights its back
#: Parameters that only some materials or lights use: parameter -> (the selecting
#: parameter, the values that use it). A sweep varying one that none of its points uses
#: would draw the same image at every value.
USED_BY = {
    "k_d": ("material", ("phong", "roughplastic")), "k_s": ("material", ("phong",)), "n": ("material", ("phong",)),
    "alpha": ("material", ("roughconductor", "roughplastic")), "conductor": ("material", ("roughconductor",)),
    "ior": ("material", ("roughplastic",)),
    "light_size": ("light", ("area",)), "spot_cutoff": ("light", ("spot",)),
}
CAMERA_DISTANCE = 7.0


def _direction(elevation_deg: float, azimuth_deg: float) -> list:
    """Unit vector at ``elevation_deg`` above the xz plane (y up), ``azimuth_deg`` from +z towards +x."""
    e, a = math.radians(elevation_deg), math.radians(azimuth_deg)
    return [math.cos(e) * math.sin(a), math.sin(e), math.cos(e) * math.cos(a)]


def _grey(value: float) -> dict:
    return {"type": "rgb", "value": [float(value)] * 3}


def parameter_range(probe: str | None, name: str):
    """``(low, high, open_low)`` of the numeric parameter ``name`` on ``probe`` (``None``: a
    scene file), or ``None`` if it has no range (a name, such as ``material``)."""
    return PROBE_RANGES.get(probe, {}).get(name, RANGES.get(name))


def _check_range(params: dict, name: str, low: float | None = None, high: float | None = None, *,
                 open_low: bool = False) -> float:
    """``params[name]`` as a float, or a one-line ``ValueError`` naming it and its range
    (``low``, ``high``, ``open_low``: by default the parameter's :data:`RANGES` entry)."""
    if low is None:
        low, high, open_low = RANGES[name]
    value = params[name]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{name} must be a number, got {value!r}")
    value = float(value)
    if value < low or value > high or (open_low and value == low):
        bracket = "(" if open_low else "["
        raise ValueError(f"{name} must be in {bracket}{low}, {high}], got {value}")
    return value


def _material(p: dict) -> dict:
    """The probed sphere's BSDF (id ``probe``)."""
    kind = p["material"]
    if kind == "phong":
        return {"type": "phong", "id": "probe", "diffuse_reflectance": _grey(_check_range(p, "k_d")),
                "specular_reflectance": _grey(_check_range(p, "k_s")),
                "exponent": _check_range(p, "n")}
    if kind == "roughconductor":
        return {"type": "roughconductor", "id": "probe", "distribution": "ggx",
                "alpha": _check_range(p, "alpha"), "material": str(p["conductor"])}
    if kind == "roughplastic":
        return {"type": "roughplastic", "id": "probe", "distribution": "ggx",
                "alpha": _check_range(p, "alpha"),
                "int_ior": _check_range(p, "ior"),
                "diffuse_reflectance": _grey(_check_range(p, "k_d"))}
    raise ValueError(f"material must be one of {', '.join(MATERIALS)}, got {kind!r}")


def _light(p: dict) -> dict:
    """The one light, at ``light_distance`` and ``light_elevation``, aimed at the sphere's centre."""
    import mitsuba as mi

    distance = _check_range(p, "light_distance")
    irradiance = _check_range(p, "irradiance")
    # By default the light sits to the side of the camera, so that the sphere's highlight is off-centre.
    position = [distance * c for c in _direction(_check_range(p, "light_elevation"),
                                                 _check_range(p, "light_azimuth"))]
    intensity = irradiance * distance ** 2  # E = I / d^2 at the centre: the same for every distance
    kind = p["light"]
    if kind == "point":
        return {"type": "point", "position": position, "intensity": _grey(intensity)}
    aim = mi.ScalarTransform4f().look_at(origin=position, target=[0, 0, 0], up=[0, 1, 0])
    if kind == "spot":
        cutoff = _check_range(p, "spot_cutoff")
        return {"type": "spot", "to_world": aim, "intensity": _grey(intensity), "cutoff_angle": cutoff,
                "beam_width": 0.75 * cutoff}
    if kind == "area":
        side = _check_range(p, "light_size")
        # A small Lambertian emitter of radiance L and area A has intensity L A along its normal.
        return {"type": "rectangle", "to_world": aim @ mi.ScalarTransform4f().scale([side / 2, side / 2, 1]),
                "emitter": {"type": "area", "radiance": _grey(intensity / side ** 2)}}
    raise ValueError(f"light must be one of {', '.join(LIGHTS)}, got {kind!r}")


def _probe_parameters(name: str, defaults: dict, overrides: dict) -> dict:
    """``defaults`` updated with ``overrides``; an unknown name is a one-line ``ValueError``."""
    unknown = sorted(set(overrides) - set(defaults))
    if unknown:
        raise ValueError(f"{name} has no parameter(s) {', '.join(unknown)}; parameters: {', '.join(defaults)}")
    return {**defaults, **overrides}


def _scene(p: dict, target: list, fov: float, objects: dict) -> dict:
    """A probe's scene: the camera at ``view_elevation`` looking at ``target`` with ``fov``
    degrees, the point's film and sampler, ``objects``, the light and the sky."""
    import mitsuba as mi

    size = int(_check_range(p, "size"))
    spp = int(_check_range(p, "spp"))
    eye = [CAMERA_DISTANCE * c for c in _direction(_check_range(p, "view_elevation"), 0.0)]
    return {
        "type": "scene",
        "camera": {"type": "perspective", "fov": fov,
                   "to_world": mi.ScalarTransform4f().look_at(origin=eye, target=target, up=[0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": size, "height": size, "rfilter": {"type": "box"}},
                   "sampler": {"type": "independent", "sample_count": spp}},
        **objects,
        "light": _light(p),
        "sky": {"type": "constant", "radiance": _grey(_check_range(p, "ambient"))},
    }


def sphere_on_floor(**overrides) -> dict:
    """The ``sphere_on_floor`` probe as a ``load_dict`` dictionary: a unit sphere of the
    probed material (BSDF id ``probe``) on a grey diffuse floor; every normal is seen, from
    normal incidence at the centre of the disc to grazing at its rim.

    Parameters: any of :data:`SPHERE_ON_FLOOR` (``material``, ``k_d``, ``k_s``, ``n``,
    ``alpha``, ``conductor``, ``ior``, ``light``, ``light_distance``, ``light_elevation``,
    ``light_azimuth``, ``light_size``, ``spot_cutoff``, ``irradiance``, ``ambient``, ``view_elevation``,
    ``size``, ``spp``); an unknown name or a value out of range is a one-line ``ValueError``.
    """
    import mitsuba as mi

    p = _probe_parameters("sphere_on_floor", SPHERE_ON_FLOOR, overrides)
    return _scene(p, [0, -0.2, 0], 30, {
        "sphere": {"type": "sphere", "center": [0, 0, 0], "radius": 1.0, "bsdf": _material(p)},
        "ground": {"type": "rectangle", "bsdf": {"type": "diffuse", "id": "floor", "reflectance": _grey(0.4)},
                   "to_world": mi.ScalarTransform4f().translate([0, -1, 0]).rotate([1, 0, 0], -90).scale(6)},
    })


#: Parameters of :func:`flat_patch`: those of the sphere probe; the view's and the light's
#: elevations are measured from the patch's plane (incidence = 90 degrees - elevation). By
#: default the light is in the mirror direction of the view (azimuth 180, same elevation),
#: so that the patch shows the specular peak.
FLAT_PATCH = {**SPHERE_ON_FLOOR, "view_elevation": 45.0, "light_azimuth": 180.0}
#: The flat patch's camera sees a small cone (a narrow field of view), so that every pixel on
#: the patch sees it at nearly the same incidence: the sweep's view axis is then one angle.
PATCH_FOV = 10.0


def flat_patch(**overrides) -> dict:
    """The ``flat_patch`` probe as a ``load_dict`` dictionary: a 2 x 2 square of the probed
    material (BSDF id ``probe``, normal +y) seen through a narrow field of view, so that each
    point's ``view_elevation`` is one incidence angle (90 - elevation) and ``light_elevation``
    another (the light must be above the plane, elevation > 0).

    Parameters: any of :data:`FLAT_PATCH` (the names of :func:`sphere_on_floor`).
    """
    import mitsuba as mi

    p = _probe_parameters("flat_patch", FLAT_PATCH, overrides)
    low, high, open_low = PROBE_RANGES["flat_patch"]["light_elevation"]
    _check_range(p, "light_elevation", low, high, open_low=open_low)
    return _scene(p, [0, 0, 0], PATCH_FOV, {
        "patch": {"type": "rectangle", "bsdf": _material(p),
                  "to_world": mi.ScalarTransform4f().rotate([1, 0, 0], -90)},
    })


#: Probe name -> (builder, its parameters with their defaults).
PROBES = {"sphere_on_floor": (sphere_on_floor, SPHERE_ON_FLOOR), "flat_patch": (flat_patch, FLAT_PATCH)}
