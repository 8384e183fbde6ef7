"""The safe hold against the released hoop's load (issue #16), ROS-free, on the model plant.

From the paper's orbit (3 s of the law) the hold begins and the released hoop rolls down
the whole pole, from z_o = 0.11 m to its lower end (-0.35 m), its contact circling the
pole at 2-4 Hz. The hold's hoop estimate is either the truth or a stale one: propagated
by the model under the hold's inputs from a start that is off (psi 0.3 rad, z_o 7 cm,
phi 0.3 rad, gamma_dot 0.15 rad/s, psi_dot 3.5 rad/s), as the estimators do without
measurements (the real-time graph test's estimate was off by that much and more). The
pole's rates must stay under the graph test's bound (0.1) with a margin, the hold's
input under the hoop's largest load, the observer inside its bound without reaching it;
the PD alone on the stale estimate breaks the bound (the failure of the graph test)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hoop_core import HoopPoleModel, Params
from hoop_core.closed_loop import run_closed_loop
from hoop_core.control.controller import ControllerConfig, HoopController, paper_gamma_dot_d
from hoop_core.control.safe_hold import HOLD_FREQUENCY_HZ, SafeHold, load_bound
from hoop_core.plant import ModelPlant
from hoop_core.scenario import initial_state

pytestmark = pytest.mark.slow
T = 0.005
BOUND = 0.1  # the real-time graph test's bound on |qp_dot| 0.5 s into the hold
STALE = np.array([0.0, 0.3, 0.07, 0.0, 0.3, 0.15, 3.5])  # q_c, nu_h estimate errors
MODEL = HoopPoleModel(Params.paper(), "xy_rxry")


@pytest.fixture(scope="module")
def orbit() -> tuple[np.ndarray, np.ndarray]:
    """The state after 3 s of the law from the paper's start (pole moving, hoop spinning)."""
    p = MODEL.params
    config = ControllerConfig.preset("default", paper_gamma_dot_d(p.r_p, p.l_h), 0.3)
    run = run_closed_loop(MODEL, HoopController(MODEL, config), *initial_state(MODEL), 3.0,
                          record_contact=False)
    return run.q[-1].copy(), run.nu[-1].copy()


class _BiasedPlant(ModelPlant):
    """The model plant with a constant generalized force `bias` [N, N m] added to u (a
    load the hold's model does not know) and an actuator that applies nothing on the
    coordinates `dead` over the times `dead_over` [s] (the hold's input there is lost)."""

    def __init__(self, bias: np.ndarray, dead: list[int] | None = None,
                 dead_over: tuple[float, float] = (0.0, 0.0)) -> None:
        super().__init__(MODEL)
        self.bias, self.dead, self.dead_over, self.t = bias, dead or [], dead_over, 0.0

    def advance(self, u: np.ndarray, duration: float):
        u = np.array(u, dtype=float)
        if self.dead_over[0] <= self.t < self.dead_over[1]:
            u[self.dead] = 0.0
        self.t += duration
        return super().advance(u + self.bias, duration)


def _hold(q: np.ndarray, nu: np.ndarray, error: np.ndarray | None, observer: bool = True,
          plant: ModelPlant | None = None, duration: float = 6.0) -> dict[str, np.ndarray]:
    """The hold from (q, nu) on `plant` (default: the model plant) until `duration` [s]
    or the hoop leaves the pole; its hoop estimate: the truth (error None) or stale,
    propagated by the model under the hold's input from the true hoop state plus `error`.
    Per tick: t, z_o, qp_dot, u, q_p - q_hold, d_hat; and the plant's stop."""
    plant = plant or ModelPlant(MODEL)
    step = plant.reset(q, nu)
    hold = SafeHold(MODEL, q[5:].copy(), "test", 0.0, period=T if observer else None)
    shadow = ModelPlant(MODEL)
    hoop = None if error is None else np.concatenate([q[:5], nu[:2]]) + error
    rows: dict[str, list] = {k: [] for k in ("t", "z_o", "qp_dot", "u", "offset", "d_hat")}
    for k in range(round(duration / T)):
        if hoop is None:
            q_est, nu_est = step.q, step.nu
        else:
            q_est = np.concatenate([hoop[:5], step.q[5:]])
            nu_est = np.concatenate([hoop[5:], step.nu[2:]])
        u = hold.u(q_est, nu_est, k * T)
        if hoop is not None:  # the stale estimate's prediction over the period
            shadow.reset(q_est, nu_est)
            predicted = shadow.advance(u, T)
            if predicted.violation is None:
                hoop = np.concatenate([predicted.q[:5], predicted.nu[:2]])
        step = plant.advance(u, T)
        if step.violation is not None:
            break
        for name, value in (("t", (k + 1) * T), ("z_o", step.q[2]), ("qp_dot", step.nu[2:]),
                            ("u", u), ("offset", step.q[5:] - hold.q_hold),
                            ("d_hat", hold.d_hat.copy())):
            rows[name].append(value)
    out = {name: np.array(values) for name, values in rows.items()}
    out["violation"] = step.violation
    return out


@pytest.mark.parametrize(("error", "spin"), [(None, 1.0), (STALE, 1.0), (STALE, 2.0)],
                         ids=["truth", "stale", "stale-fast-hoop"])
def test_the_hold_keeps_the_pole_still_while_the_hoop_slides_the_whole_pole(orbit, error,
                                                                             spin):
    """spin: the orbit's gamma_dot times it at the hold's start (2: 2.1 rad/s, faster than
    the graph test's hoop, 1.5-1.8 rad/s in the hold). Measured: |qp_dot| after 0.5 s at
    most 0.028, 0.027, 0.057 rad/s (the PD alone on the truth: 0.040, 0.040, 0.032, on
    the stale estimate 0.134 at spin 1); the hold's input after the braking at most
    3.4 N, 1.3 N m (spin 2: 10.0 N, 3.2 N m); |d_hat| at most 3.1 N, 1.2 N m (spin 2:
    8.2 N, 2.9 N m; bound 12.9 N, 4.5 N m)."""
    q, nu = orbit
    run = _hold(q, np.concatenate([[spin * nu[0]], nu[1:]]), error)
    assert "past its lower end" in (run["violation"] or "")
    assert run["z_o"][0] > 0.1 and run["z_o"][-1] < -0.34  # the whole length below 0.1 m
    held = run["t"] > 0.5
    assert np.abs(run["qp_dot"][held]).max() < 0.7 * BOUND
    assert np.abs(run["offset"][held]).max() < 0.01  # [m, rad] of the pose held
    d_max = load_bound(MODEL)
    assert (np.abs(run["u"][held]) < d_max).all()  # under the hoop's largest load
    assert (np.abs(run["d_hat"]) < 0.7 * d_max).all()  # not wound up to its bound


def test_the_pd_alone_on_a_stale_estimate_lets_the_pole_move_past_the_bound(orbit):
    """The hold before the observer (the model's terms at the stale estimate, its rates
    included): the pole's tilt rates reach 0.13 rad/s as the hoop nears the pole's end,
    as in the graph test's failures (0.14). The test above is not trivially met."""
    run = _hold(*orbit, STALE, observer=False)
    held = run["t"] > 0.5
    assert np.abs(run["qp_dot"][held]).max() > BOUND


def test_a_constant_load_is_cancelled_integral_action(orbit):
    """A constant force and torque the model does not know (2 N on x, 0.3 N m on alpha1):
    the PD alone is offset by d / (M_p omega^2) (1.3 mm, 4.6 mrad), the observer brings
    the pose back (integral action: measured 0.09 mm, 0.10 mrad, the hoop's load turning)
    and its estimate to the load."""
    q, nu = orbit
    bias = np.array([2.0, 0.0, 0.3, 0.0])
    plain = _hold(q, nu, None, observer=False, plant=_BiasedPlant(bias), duration=2.0)
    observed = _hold(q, nu, None, plant=_BiasedPlant(bias), duration=2.0)
    last = plain["t"] > 1.5
    omega = 2.0 * math.pi * HOLD_FREQUENCY_HZ
    static = bias / (np.diag(MODEL.mass_matrix(q))[2:] * omega**2)
    for i in (0, 2):
        assert plain["offset"][last][:, i].mean() == pytest.approx(static[i], rel=0.25)
        assert np.abs(observed["offset"][last][:, i]).max() < 0.15 * static[i]
    # the hoop's turning load averages out over the last half-second (measured 1.98 N,
    # 0.296 N m; without the bias -0.02 N, -0.004 N m)
    assert observed["d_hat"][last].mean(axis=0) == pytest.approx(bias, abs=0.05)


def test_a_lost_actuator_winds_the_observer_up_to_its_bound_only(orbit):
    """The hold's input on x lost for 0.5 s once the pole is held (from 1 s on; the
    actuator applies nothing, unreported): the observer takes it for a load and reaches
    its bound on x, no further; once the actuator is back it unwinds and the pole comes
    to rest again (|qp_dot| < 0.05 1 s later)."""
    q, nu = orbit
    run = _hold(q, nu, None, duration=3.5,
                plant=_BiasedPlant(np.zeros(4), dead=[0], dead_over=(1.0, 1.5)))
    d_max = load_bound(MODEL)
    assert np.abs(run["d_hat"][:, 0]).max() == pytest.approx(d_max[0])
    assert (np.abs(run["d_hat"]) <= d_max).all()
    assert np.abs(run["qp_dot"][run["t"] > 2.5]).max() < 0.05


def test_the_observer_learns_nothing_across_a_gap_and_needs_t():
    """The braking and a gap between calls (ticks without a pole state) leave d_hat as
    it was; a hold
    with the observer called without t is an error, and bad settings are named."""
    q, nu = initial_state(MODEL)
    hold = SafeHold(MODEL, q[5:].copy(), "test", 0.0, period=T)
    hold.u(q, nu, 0.0)  # the first tick: the braking from here
    moved = nu.copy()
    moved[2] += 1.0  # as if the pole had been pushed
    braking = round(hold.braking / T) * T
    hold.u(q, nu, braking - 2 * T)
    hold.u(q, moved, braking - T)
    assert (hold.d_hat == 0.0).all()  # still braking
    hold.u(q, nu, braking + 2 * T)
    assert (hold.d_hat == 0.0).all()  # after a gap
    hold.u(q, moved, braking + 3 * T)
    assert (hold.d_hat != 0.0).any()
    with pytest.raises(ValueError, match="needs t"):
        hold.u(q, nu)
    with pytest.raises(ValueError, match="period"):
        SafeHold(MODEL, q[5:].copy(), "", 0.0, period=-1.0)
    with pytest.raises(ValueError, match="theta_dot_max"):
        load_bound(MODEL, math.nan)
