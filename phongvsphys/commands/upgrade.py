"""``phongvsphys upgrade OLD.xml -o NEW.xml``: a Mitsuba 0.3-0.6 scene made loadable in Mitsuba 3.

The rewrite is :func:`phongvsphys.legacy.upgrade.upgrade_scene` (Mitsuba's own parser and
``transform_upgrade``, plus what they do not handle); each change is one line on stderr.
The result is loaded by Mitsuba before it replaces ``NEW.xml`` (so a scene that still does
not load is reported, and nothing is written), and the input is never overwritten. The files
it ``<include>``s are upgraded with it and inlined into ``NEW.xml`` (they are never changed).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Optional

import typer

from ..errors import UserError, not_a_file
from ..output import atomic_file, check_output_file
from ..scene_io import is_utf8_name
from .defines import HELP as DEFINE_HELP, parse_defines  # noqa: F401 (parse_defines: its former home)


def run_upgrade(old: Path, new: Path, variant: str | None = None, check: bool = True, echo=print,
                report=print, force: bool = True, parameters: dict | None = None) -> list[str]:
    """Upgrade the scene file ``old`` into ``new``; return the list of changes.

    Parameters: ``old`` the Mitsuba 0.x scene; ``new`` the output file (not ``old``);
    ``variant`` Mitsuba variant (default: :func:`phongvsphys.set_variant`'s choice);
    ``check`` load the result with ``mi.load_file`` before it replaces ``new``; ``echo``
    where the final line goes; ``report`` where each change goes (stderr in the CLI);
    ``force`` replace ``new`` if it exists (``False``: refuse, as the CLI does without ``--force``);
    ``parameters`` the ``-D`` values for the scene's ``$name`` attributes (and its includes').
    """
    import phongvsphys

    old, new = Path(old), check_output_file(Path(new))
    if not_a_file(old, "scene file"):
        raise UserError(f"upgrade: {not_a_file(old, 'scene file')}")
    if not is_utf8_name(new.resolve()):
        raise UserError(f"upgrade: the output {str(new)!r}: its name is not valid UTF-8, which Mitsuba cannot "
                        f"open; give another -o")
    if new.exists() and new.resolve() == old.resolve():
        raise UserError(f"upgrade: the output {new} is the input; give another -o (the old scene is kept)")
    check_output_file(new, replace=force)
    phongvsphys.set_variant(variant)
    import mitsuba as mi

    from ..legacy import upgrade as legacy_upgrade

    real_new = Path(os.path.realpath(new)) if new.is_symlink() else new  # a link: its file is written
    rewrite = legacy_upgrade.upgrade_scene(legacy_upgrade.read_scene_text(old), str(old), old.parent, real_new.parent,
                                            parameters)
    # The old name as the header can hold it (one that is not UTF-8 with its bytes escaped).
    old_name = old.name.encode("utf-8", "backslashreplace").decode("utf-8")
    header = legacy_upgrade.xml_comment(f"Upgraded from {old_name} to Mitsuba {legacy_upgrade.SCENE_VERSION} by phongvsphys "
                                   f"upgrade. The phong BSDF is phongvsphys's plugin: import phongvsphys and call "
                                   f"phongvsphys.set_variant() before mitsuba.load_file.")
    for line in rewrite.changes:
        report(f"upgrade: {line}")
    # Written beside its destination (so that relative file names in the scene resolve when it
    # is checked) and renamed into place only once it loads (a link: beside the file it names).
    with atomic_file(new, ".xml") as tmp:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(header + "\n" + rewrite.text)
        if check:
            try:
                mi.load_file(tmp)
            except Exception as exc:  # Mitsuba's reason, one line
                raise UserError(f"upgrade: the upgraded scene still does not load in Mitsuba 3: "
                                f"{legacy_upgrade.last_line(exc, str(tmp), str(new))}") from None
    echo(f"wrote {new} ({len(rewrite.changes)} changes)")
    return rewrite.changes


def register(app: typer.Typer) -> None:
    """Add the ``upgrade`` command to ``app``."""

    @app.command()
    def upgrade(
        old: Path = typer.Argument(..., metavar="OLD.xml", help="A Mitsuba 0.3-0.6 scene."),
        out: Path = typer.Option(..., "--out", "-o", metavar="NEW.xml",
                                 help="Where to write the Mitsuba 3 scene (a link: the file it points to)."),
        check: bool = typer.Option(True, "--check/--no-check", help="Load the result in Mitsuba before writing it."),
        variant: Optional[str] = typer.Option(None, "--variant", help="Mitsuba variant (default: best available)."),
        force: bool = typer.Option(False, "--force", help="Replace NEW.xml if it exists."),
        define: list[str] = typer.Option([], "-D", "--define", metavar="NAME=VALUE",
                                         help=DEFINE_HELP),
    ) -> None:
        """Make a Mitsuba 0.3-0.6 scene load in Mitsuba 3 with the phong plugin; list each change on stderr.

        The files the scene <include>s are upgraded too and inlined: NEW.xml is one self-contained file, and the included files (like OLD.xml) are not changed.
        """
        run_upgrade(old, out, variant, check, echo=typer.echo, report=lambda line: typer.echo(line, err=True),
                    force=force, parameters=parse_defines(define))
