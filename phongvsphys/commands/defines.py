"""``-D NAME=VALUE``: a value for ``$NAME`` in a scene file and its includes, as ``mitsuba -D``
(Mitsuba 3's parser substitutes it; a ``<default name="NAME" value="..."/>`` in the file is
the value where none is given). ``upgrade``, ``report`` and ``render`` take it."""

from __future__ import annotations

#: The option's help, one for every command that takes it.
HELP = "A value for $NAME in the scene and its includes (as mitsuba -D); repeatable."


def parse_defines(defines, command: str = "upgrade") -> dict:
    """``-D name=value`` options (``mitsuba -D`` syntax) as a dict of strings.

    ``defines``: the option's values (``None``: none); ``command``: the sub-command, named in
    the error. A malformed one, or one name given twice with two values, is a one-line
    ``UserError``."""
    from ..errors import UserError
    from ..scene_io import PARAMETER_NAME

    parameters: dict = {}
    for define in defines or ():
        name, equals, value = define.partition("=")
        if not equals or not PARAMETER_NAME.fullmatch(name):
            raise UserError(f"{command}: -D {define!r}: give -D name=value (a name of letters, digits and _)")
        if name in parameters and parameters[name] != value:
            raise UserError(f"{command}: -D {name}= given twice ({parameters[name]!r} and {value!r}); give it once")
        parameters[name] = value
    return parameters
