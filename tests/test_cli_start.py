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
