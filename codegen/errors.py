"""The one error type that the command line turns into a message and exit status 2."""


class UserError(Exception):
    """Bad input from the user (configuration, options, files): one clear message, no traceback."""
