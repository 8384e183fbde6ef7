"""The Pinocchio model against the independent sympy derivation (Lagrange-d'Alembert)."""

from __future__ import annotations

import numpy as np
import pytest

from hoop_core import HoopPoleModel, Params
from hoop_core.symbolic_model import SymbolicHoopPoleModel


def _random_state(m: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    q = np.concatenate([rng.uniform(-np.pi, np.pi, 1), rng.uniform(-0.7, 0.7, 1),
                        rng.uniform(-0.3, 0.3, 1), rng.uniform(-np.pi, np.pi, 1),
                        rng.uniform(-0.7, 0.7, 1), rng.uniform(-0.5, 0.5, m)])
    return q, rng.normal(size=2 + m) * 2.0


def _relative_error(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


@pytest.mark.parametrize("pole_dofs", ["xy_rxry", "xyz", "rxry", "xy_rxry_z", "full"])
def test_terms_and_forward_dynamics_agree(pole_dofs: str) -> None:
    params = Params.paper().with_changes(m_p=3.0, r_h=0.01)  # off Table I, to catch typos
    pinocchio_model = HoopPoleModel(params, pole_dofs)
    sympy_model = SymbolicHoopPoleModel(params, pole_dofs)
    rng = np.random.default_rng(11)
    for _ in range(10):
        q, nu = _random_state(pinocchio_model.m, rng)
        u = rng.normal(size=pinocchio_model.m) * 3.0
        for ours, oracle in zip(pinocchio_model.terms(q, nu), sympy_model.terms(q, nu),
                                strict=True):
            assert _relative_error(ours, oracle) < 1e-9
        assert _relative_error(pinocchio_model.forward_dynamics(q, nu, u),
                               sympy_model.forward_dynamics(q, nu, u)) < 1e-9
        assert pinocchio_model.energy(q, nu) == pytest.approx(sympy_model.energy(q, nu),
                                                               rel=1e-12)
        np.testing.assert_allclose(pinocchio_model.hoop_pose_world(q)[1],
                                   sympy_model.hoop_center_world(q), atol=1e-14)
