"""Exceptions the core raises for bad input (shown to users as one-line errors)."""


class InputError(ValueError):
    """A user or upstream input is invalid (bad fault, state, file, or configuration)."""
