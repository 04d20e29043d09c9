"""The one exception type for bad user input; the CLI turns it into a one-line error, exit 2."""


class UserError(ValueError):
    """Bad input from the user (a file, a parameter, a BSDF spec): the message says what is wrong."""
