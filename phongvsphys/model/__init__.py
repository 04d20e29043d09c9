"""The lecture's lighting model, as Dr.Jit functions: the one place where its formulas live.

Every formula of the empirical model and of its energy-normalised BRDF form is written
here once, and the ``phong`` BSDF plugin, the standalone evaluator, the fits and the plots
all call these functions. They are generic over Dr.Jit array types: the same code runs on
Python floats, scalar variants, and JIT (LLVM / CUDA) arrays, with or without AD.

Conventions, stated once (the rest of the package refers here):

- **Direction convention.** All direction vectors are unit length and point *away* from
  the surface point: ``L`` (``light_dir``) towards the light, ``V`` (``view_dir``)
  towards the viewer, ``N`` the surface normal. In Mitsuba's BSDF interface ``si.wi`` is
  ``V`` and ``wo`` is ``L``, both in the local shading frame, where ``N = +z``.
- ``(x)+ = max(x, 0)``.
- Angles passed in are in radians unless a name ends in ``_deg``.
- The lecture's total, per light ``i`` and per colour channel::

      I = k_a I_a + sum_i f_att,i I_i ( k_d (N.L)+ + k_s ((V.R)+)^n ),   R = 2 (N.L) N - L

- A specular lobe is an object (:class:`PhongLobe`, :class:`BlinnLobe`, chosen once by
  :func:`lobe`) holding its cosine, normalisation, BRDF, sampling and density side by
  side, as pbrt-v4's BxDFs and Mitsuba 3's BSDFs do; the module-level functions taking a
  lobe name (:func:`lobe_cosine`, :func:`specular_brdf`, :func:`specular_albedo`) are thin
  wrappers around it.

The package's modules: :mod:`.terms` (the lecture's terms), :mod:`.lobes` (the specular
lobes), :mod:`.falloffs` (the spot falloffs, as objects), :mod:`.phong_bsdf` (the ``phong``
BSDF's energy rule, sampling weight and mixture).
They import nothing of phongvsphys outside this package.

Sources: Phong, "Illumination for computer generated pictures", CACM 1975; Blinn,
"Models of light reflection for computer synthesized pictures", SIGGRAPH 1977;
Lafortune & Willems, "Using the modified Phong reflectance model for physically based
rendering", 1994; the OpenGL 2.1 specification, section 2.14.1; Mitsuba 0.6 ``phong``.
"""


from .lobes import (DEFAULT_LOBE, LOBES, BlinnLobe, PhongLobe, SpecularLobe, blinn_normalization,  # noqa: F401
                    blinn_normalization_approx, lobe, lobe_cosine, phong_normalization, specular_albedo,
                    specular_brdf)
from .phong_bsdf import ENERGY_TOLERANCE, PhongMixture, energy_scale, specular_sampling_weight  # noqa: F401
from .terms import (INV_PI, INV_TWO_PI, POWER_BITS, clamped_power, clamped_power_bits, cosine_power_pdf,  # noqa: F401
                    diffuse_brdf, exponent_bits,
                    distance_attenuation, half_vector, half_vector_jacobian, lambert, opengl_power, phong_lobe,
                    reflect, reflect_about, sample_cosine_power, spot_falloff_mitsuba, spot_falloff_opengl,
                    square_to_disk, square_to_rectangle, square_to_triangle, unit_and_length)
from .falloffs import MitsubaSpotFalloff, OpenGLSpotFalloff, SpotFalloff  # noqa: F401
