"""The one error type a user sees: printed as one line, exit code 2, never a traceback."""


class WorkbenchError(Exception):
    """Bad input or a state the user must fix; the message says what and where."""
