"""Errors that the CLI reports as one clear line with exit code 2."""


class UsageError(ValueError):
    """Bad input from the user: a file, key or value that is not allowed."""
