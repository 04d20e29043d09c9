"""Sub-commands of the ``phongvsphys`` CLI; each module has ``register(app)``.

To add a command: write ``phongvsphys/commands/NAME.py`` with ``register(app)`` and add
its module to the tuple below (one line each).
"""

from . import report
from . import bench
from . import analyze
from . import fit
from . import scenes
from . import doctor
from . import upgrade
from . import sweep
from . import render
from . import verify
from . import import_obj
from . import convert

COMMAND_MODULES = (
    report,
    bench,
    analyze,
    fit,
    scenes,
    doctor,
    upgrade,
    sweep,
    render,
    verify,
    import_obj,
    convert,
)
