"""Checks of configuration values shared by the core's dataclasses: a bad value is a
ValueError naming the field, never a silent wrong answer."""

from __future__ import annotations

import math
from collections.abc import Iterable


def require_finite(config: object, names: Iterable[str], *, strict: bool = True,
                   what: str = "") -> None:
    """ValueError unless every field `names` of `config` is finite and positive (strict)
    or non-negative (not strict); `what` prefixes the field's name in the message (e.g.
    "gain")."""
    for name in names:
        value = getattr(config, name)
        if not (math.isfinite(value) and (value > 0.0 if strict else value >= 0.0)):
            sign = "positive" if strict else "non-negative"
            label = f"{what} {name}" if what else name
            raise ValueError(f"{label} must be {sign} and finite, got {value}")
