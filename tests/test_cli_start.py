"""A CLI start imports only what the command needs: ``phongvsphys -h`` (and each command's
``-h``) must not import drjit, mitsuba, colour or matplotlib, whose imports take seconds
(``import colour`` alone about 3 s, through ``colour.plotting``). Checked on ``sys.modules``
of a fresh interpreter, not by a timing."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

HEAVY = ("drjit", "mitsuba", "colour", "matplotlib")

_PROBE = """
import contextlib, io, json, sys
from phongvsphys.cli import main
heavy = {heavy!r}
seen = {{}}
for argv in {argvs!r}:
    with contextlib.redirect_stdout(io.StringIO()) as out:
        status = main(argv)
    seen[" ".join(argv)] = [status, "Usage" in out.getvalue(), [m for m in heavy if m in sys.modules]]
print(json.dumps(seen))
"""


@pytest.mark.slow
def test_help_imports_no_heavy_library():
    argvs = [["-h"]] + [[name, "-h"] for name in ("report", "bench", "analyze", "fit", "scenes", "doctor",
                                                   "upgrade", "sweep", "render")]
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    done = subprocess.run([sys.executable, "-c", _PROBE.format(heavy=HEAVY, argvs=argvs)], env=env,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    seen = json.loads(done.stdout.strip().splitlines()[-1])
    for argv, (status, printed_usage, imported) in seen.items():
        assert status == 0 and printed_usage, f"phongvsphys {argv}: status {status}, help printed: {printed_usage}"
        assert imported == [], f"phongvsphys {argv} imported {imported}"


@pytest.mark.slow
def test_probe_sees_an_import():
    """The probe can fail: a command that runs (``doctor``) imports drjit, and the probe sees it."""
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    done = subprocess.run([sys.executable, "-c", _PROBE.format(heavy=HEAVY, argvs=[["doctor"]])], env=env,
                          capture_output=True, text=True, timeout=300)
    seen = json.loads(done.stdout.strip().splitlines()[-1])
    assert "drjit" in seen["doctor"][2]


_BLAS_PROBE = """
import json, os, sys
seen = []
class AtNumpy:  # the variable as NumPy (and its OpenBLAS) find it when first imported
    def find_spec(self, name, path, target=None):
        if name == "numpy" and not seen:
            seen.append(os.environ.get("OPENBLAS_NUM_THREADS"))
        return None
sys.meta_path.insert(0, AtNumpy())
from phongvsphys.cli import main
main(["scenes", "--help"])
import numpy
print(json.dumps(seen))
"""


@pytest.mark.parametrize("users, expected", [(None, "1"), ("3", "3")])
def test_the_cli_keeps_openblas_to_one_thread_unless_the_user_says(users, expected):
    """NumPy's OpenBLAS threads busy-wait on the cores Dr.Jit's kernels use, for 3 x 3 colour
    matrices: the CLI sets one thread before NumPy is first imported (it reads the variable
    then), and keeps a value the user set."""
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    env["PYTHONPATH"] = str(Path(__file__).resolve().parents[1])
    if users is not None:
        env["OPENBLAS_NUM_THREADS"] = users
    done = subprocess.run([sys.executable, "-c", _BLAS_PROBE], env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout.strip().splitlines()[-1]) == [expected]
