"""HoopPoleModel.split: the named parts of a state (SPEC §1 order)."""

from __future__ import annotations

import numpy as np
import pytest

from hoop_core import HoopPoleModel, Params
from hoop_core.params import CONTACT_COORDS
from hoop_core.scenario import initial_state


@pytest.mark.parametrize("pole_dofs", ["xy_rxry", "xyz", "full"])
def test_split_names_the_parts_as_views(pole_dofs: str) -> None:
    model = HoopPoleModel(Params.paper(), pole_dofs)
    rng = np.random.default_rng(3)
    q, nu = rng.normal(size=model.nq), rng.normal(size=model.nv)
    parts = model.split(q, nu)
    assert parts.q_c.shape == (len(CONTACT_COORDS),)
    assert parts.q_p.shape == parts.qp_dot.shape == (model.m,)
    assert parts.nu_h.shape == (2,)
    np.testing.assert_array_equal(np.concatenate([parts.q_c, parts.q_p]), q)
    np.testing.assert_array_equal(np.concatenate([parts.nu_h, parts.qp_dot]), nu)
    np.testing.assert_array_equal(parts.x, np.concatenate([parts.q_p, parts.qp_dot]))
    for part, whole in ((parts.q_c, q), (parts.q_p, q), (parts.nu_h, nu), (parts.qp_dot, nu)):
        assert np.shares_memory(part, whole)


def test_split_follows_the_coordinate_names() -> None:
    """On the paper's start (SPEC §4): theta = pi in q_c, gamma_dot = 0.8 in nu_h, pole at rest."""
    model = HoopPoleModel(Params.paper(), "xy_rxry")
    q, nu = initial_state(model)
    parts = model.split(q, nu)
    named = dict(zip(CONTACT_COORDS, parts.q_c.tolist(), strict=True))
    assert named["theta"] == pytest.approx(np.pi)
    assert named["z_o"] == pytest.approx(0.05)
    assert named["psi"] == pytest.approx(0.05)
    assert parts.nu_h.tolist() == pytest.approx([0.8, 0.0])
    assert not parts.q_p.any() and not parts.qp_dot.any()


@pytest.mark.parametrize(
    ("q_shape", "nu_shape"), [((8,), (6,)), ((10,), (6,)), ((9,), (5,)), ((1, 9), (6,))],
)
def test_split_rejects_wrong_shapes(q_shape: tuple[int, ...], nu_shape: tuple[int, ...]) -> None:
    model = HoopPoleModel(Params.paper(), "xy_rxry")  # nq = 9, nv = 6
    with pytest.raises(ValueError, match="split needs q of shape"):
        model.split(np.zeros(q_shape), np.zeros(nu_shape))
