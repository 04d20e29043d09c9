"""Mesa's fixed-function lighting in a process of its own (used by test_opengl_mesa.py).

Why a separate process: Debian's libOSMesa links libLLVM 15 (llvmpipe) while drjit runs
on libLLVM 19; two LLVMs in one process clash (an intermittent crash of the test run was
seen). This worker imports neither drjit nor phongvsphys.

Reads from stdin a JSON list of jobs, each
``{"global_ambient", "material": {ambient, diffuse, specular, emission, shininess},
"lights": [{position (4), ambient, diffuse, specular, attenuation (3), spot_direction (3),
spot_exponent, spot_cutoff}], "position": [[x, y, z]], "normal": [[x, y, z]]}``, all in eye
space (modelview = identity: the eye is the origin, local viewer), and writes to stdout a
JSON list with, per job, the lit colours ``[[r, g, b], ...]`` from feedback mode
(``GL_3D_COLOR``: floats, before any framebuffer quantisation).
"""

import json
import os
import sys

os.environ["PYOPENGL_PLATFORM"] = "osmesa"  # before OpenGL is imported: headless Mesa

from OpenGL import GL, arrays, osmesa  # noqa: E402
from OpenGL.raw.GL.VERSION import GL_1_0 as GL_RAW  # noqa: E402  (PyOpenGL 3.1's glRenderMode wrapper breaks on 3.11)

FEEDBACK_FLOATS_PER_POINT = 8  # GL_POINT_TOKEN, x, y, z, r, g, b, a


def _rgba(colour, alpha=1.0):
    return (GL.GLfloat * 4)(*[float(c) for c in colour][:3], alpha)


def shade(job, extent=1000.0):
    GL.glMatrixMode(GL.GL_PROJECTION)
    GL.glLoadIdentity()
    GL.glOrtho(-extent, extent, -extent, extent, -extent, extent)
    GL.glMatrixMode(GL.GL_MODELVIEW)
    GL.glLoadIdentity()  # lights are given after this: their positions are eye space as given
    GL.glEnable(GL.GL_LIGHTING)
    for cap in (GL.GL_NORMALIZE, GL.GL_RESCALE_NORMAL, GL.GL_COLOR_MATERIAL):
        GL.glDisable(cap)
    GL.glLightModeli(GL.GL_LIGHT_MODEL_LOCAL_VIEWER, GL.GL_TRUE)
    GL.glLightModeli(GL.GL_LIGHT_MODEL_TWO_SIDE, GL.GL_FALSE)
    GL.glLightModeli(GL.GL_LIGHT_MODEL_COLOR_CONTROL, GL.GL_SINGLE_COLOR)
    GL.glLightModelfv(GL.GL_LIGHT_MODEL_AMBIENT, _rgba(job["global_ambient"]))
    material, face = job["material"], GL.GL_FRONT_AND_BACK
    GL.glMaterialfv(face, GL.GL_AMBIENT, _rgba(material["ambient"]))
    GL.glMaterialfv(face, GL.GL_DIFFUSE, _rgba(material["diffuse"]))
    GL.glMaterialfv(face, GL.GL_SPECULAR, _rgba(material["specular"]))
    GL.glMaterialfv(face, GL.GL_EMISSION, _rgba(material["emission"]))
    GL.glMaterialf(face, GL.GL_SHININESS, float(material["shininess"]))
    for index in range(8):
        GL.glDisable(GL.GL_LIGHT0 + index)
    for index, light in enumerate(job["lights"]):
        gl_light = GL.GL_LIGHT0 + index
        GL.glEnable(gl_light)
        GL.glLightfv(gl_light, GL.GL_AMBIENT, _rgba(light["ambient"]))
        GL.glLightfv(gl_light, GL.GL_DIFFUSE, _rgba(light["diffuse"]))
        GL.glLightfv(gl_light, GL.GL_SPECULAR, _rgba(light["specular"]))
        GL.glLightfv(gl_light, GL.GL_POSITION, (GL.GLfloat * 4)(*light["position"]))
        for pname, value in zip((GL.GL_CONSTANT_ATTENUATION, GL.GL_LINEAR_ATTENUATION,
                                 GL.GL_QUADRATIC_ATTENUATION), light["attenuation"]):
            GL.glLightf(gl_light, pname, float(value))
        GL.glLightfv(gl_light, GL.GL_SPOT_DIRECTION, (GL.GLfloat * 3)(*light["spot_direction"]))
        GL.glLightf(gl_light, GL.GL_SPOT_EXPONENT, float(light["spot_exponent"]))
        GL.glLightf(gl_light, GL.GL_SPOT_CUTOFF, float(light["spot_cutoff"]))

    count = len(job["position"])
    size = FEEDBACK_FLOATS_PER_POINT * count + 16
    feedback = (GL.GLfloat * size)()
    GL_RAW.glFeedbackBuffer(size, GL.GL_3D_COLOR, feedback)
    GL_RAW.glRenderMode(GL.GL_FEEDBACK)
    GL.glBegin(GL.GL_POINTS)
    for p, n in zip(job["position"], job["normal"]):
        GL.glNormal3f(*n)
        GL.glVertex3f(*p)
    GL.glEnd()
    written = GL_RAW.glRenderMode(GL.GL_RENDER)
    if GL.glGetError() != GL.GL_NO_ERROR:
        raise RuntimeError("OpenGL error during feedback")
    values = list(feedback)[:written]
    records = [values[i:i + FEEDBACK_FLOATS_PER_POINT] for i in range(0, written, FEEDBACK_FLOATS_PER_POINT)]
    if len(records) != count or any(r[0] != GL.GL_POINT_TOKEN for r in records):
        raise RuntimeError(f"feedback returned {len(records)} records for {count} points")
    return [r[4:7] for r in records]


def main():
    context = osmesa.OSMesaCreateContextExt(osmesa.OSMESA_RGBA, 24, 0, 0, None)
    if not context:
        raise RuntimeError("OSMesaCreateContextExt failed")
    buffer = arrays.GLubyteArray.zeros((4, 4, 4))
    if not osmesa.OSMesaMakeCurrent(context, buffer, GL.GL_UNSIGNED_BYTE, 4, 4):
        raise RuntimeError("OSMesaMakeCurrent failed")
    if b"Mesa" not in GL.glGetString(GL.GL_VERSION):
        raise RuntimeError(f"not Mesa: {GL.glGetString(GL.GL_VERSION)!r}")
    jobs = json.load(sys.stdin)
    json.dump([shade(job) for job in jobs], sys.stdout)
    osmesa.OSMesaDestroyContext(context)


if __name__ == "__main__":
    main()
