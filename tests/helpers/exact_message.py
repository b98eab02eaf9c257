"""The regular expression of one exact error message, for ``pytest.raises(..., match=...)``."""

from __future__ import annotations

import re


def full(message: str) -> str:
    """A regular expression that matches exactly ``message``."""
    return "^" + re.escape(message) + "$"
