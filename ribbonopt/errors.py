"""Error types shared by all stages."""

__all__ = ["ProblemError", "DesignGoalError"]


class ProblemError(ValueError):
    """Bad user input: names the file, the key, the bad value and what is allowed.

    The CLI turns it into a one-line message and exit status 2.
    """

    def __init__(self, message: str, *, file: str | None = None, key: str | None = None):
        self.file = file
        self.key = key
        where = ""
        if file:
            where += f"{file}: "
        if key:
            where += f"[{key}] "
        super().__init__(where + message)


class DesignGoalError(RuntimeError):
    """A design goal cannot be met (CLI exit status 1)."""
