"""The report layer's user-facing error."""

from __future__ import annotations


class ReportError(Exception):
    """A problem with what the user asked for, in one line (the CLI exits 2)."""
