"""Initial states by coordinate name (SPEC §4) and their overrides (`--init NAME=VALUE`)."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping

import numpy as np

from hoop_core.model import HoopPoleModel
from hoop_core.params import CONTACT_COORDS

# The paper's initial state (SPEC §4); pole coordinates and rates start at zero.
PAPER_INITIAL = {"gamma": 0.0, "psi": 0.05, "z_o": 0.05, "theta": math.pi, "phi": -0.05,
                 "gamma_dot": 0.8, "psi_dot": 0.0}


def state_names(model: HoopPoleModel) -> tuple[str, ...]:
    """Names accepted by `initial_state`: q's names, then the free rates (nu) with `_dot`."""
    pole = model.pole_names
    return (*CONTACT_COORDS, *pole, "gamma_dot", "psi_dot", *(f"{n}_dot" for n in pole))


def initial_state(
    model: HoopPoleModel, overrides: Mapping[str, float] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(q0, nu0): the paper's initial state with `overrides` applied by name.

    z_o_dot, theta_dot and phi_dot are not free: they follow from the constraints.
    """
    values = dict.fromkeys(state_names(model), 0.0)
    values.update(PAPER_INITIAL)
    for name, value in (overrides or {}).items():
        if name not in values:
            hint = " (it follows from the rolling constraints)" if name in (
                "z_o_dot", "theta_dot", "phi_dot") else ""
            raise ValueError(
                f"unknown initial-state name {name!r}{hint}; known: {', '.join(values)}"
            )
        if not math.isfinite(value):
            raise ValueError(f"initial value of {name} must be finite, got {value}")
        values[name] = float(value)
    q0 = np.array([values[n] for n in (*CONTACT_COORDS, *model.pole_names)])
    nu0 = np.array(
        [values["gamma_dot"], values["psi_dot"], *(values[f"{n}_dot"] for n in model.pole_names)]
    )
    violation = model.domain_violation(q0)
    if violation is not None:
        raise ValueError(f"initial state outside the model's domain: {violation}")
    return q0, nu0


def parse_assignments(items: Iterable[str]) -> dict[str, float]:
    """Parse ['NAME=VALUE', ...] into a dict, with a clear error on a malformed item."""
    result: dict[str, float] = {}
    for item in items:
        name, sep, text = item.partition("=")
        if not sep or not name.strip():
            raise ValueError(f"expected NAME=VALUE, got {item!r}")
        try:
            result[name.strip()] = float(text)
        except ValueError:
            raise ValueError(f"value of {name.strip()!r} is not a number: {text!r}") from None
    return result
