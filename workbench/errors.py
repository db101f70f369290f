"""The one exception type for a user's mistake: the CLI prints it as a single line and exits non-zero."""


class WorkbenchError(Exception):
    """A problem with the user's input (a file, a flag, a recording), worded for the user."""

    def __init__(self, message: str, path: object | None = None):
        self.path = path
        super().__init__(f"{path}: {message}" if path is not None else message)
