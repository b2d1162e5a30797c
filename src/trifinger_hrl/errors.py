"""The base of the errors this package raises for bad input or a missing resource.

Each error also derives from the built-in error it refines (``ValueError`` for bad
input, ``RuntimeError`` for an environment that cannot run the request), so callers
that catch those keep working. The command line catches ``TrifingerHrlError`` alone:
its message, one line, is what the user sees (exit code 2).
"""


class TrifingerHrlError(Exception):
    """An error with a message meant for the user: what was wrong, and where."""
