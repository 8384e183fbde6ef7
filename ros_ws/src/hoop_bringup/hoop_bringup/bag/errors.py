"""Errors raised by the bag tools."""

from __future__ import annotations


class BagError(Exception):
    """A bag or MCAP file is missing, unreadable, corrupt, or cannot be written."""


def describe(exc: BaseException) -> str:
    """A one-line description of a low-level read error (some have no message)."""
    return str(exc) or type(exc).__name__
