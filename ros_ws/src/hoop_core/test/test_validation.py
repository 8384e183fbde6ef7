"""`hoop_core.validation.require_finite`: the field named in the error, both signs."""

from dataclasses import dataclass

import pytest

from hoop_core.validation import require_finite


@dataclass
class _Config:
    gain: float = 1.0
    margin: float = 0.0


def test_accepts_finite_values_of_the_right_sign() -> None:
    require_finite(_Config(), ("gain",))
    require_finite(_Config(), ("gain", "margin"), strict=False)


@pytest.mark.parametrize("value", [0.0, -1.0, float("nan"), float("inf")])
def test_strict_refuses_non_positive_and_non_finite(value: float) -> None:
    with pytest.raises(ValueError, match="gain must be positive and finite"):
        require_finite(_Config(gain=value), ("gain",))


@pytest.mark.parametrize("value", [-1e-12, float("nan"), float("-inf")])
def test_non_strict_refuses_negative_and_non_finite(value: float) -> None:
    with pytest.raises(ValueError, match="shaping margin must be non-negative and finite"):
        require_finite(_Config(margin=value), ("margin",), strict=False, what="shaping")
