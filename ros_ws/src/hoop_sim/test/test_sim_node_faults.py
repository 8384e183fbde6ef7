"""hoop_sim fed bad commands by a test peer (issue #8): a NaN command, wrong joint
names, a stamp from the future, a duplicate and an off-grid stamp are dropped (the plant
does not move), counted on /diagnostics, and the next good command is applied."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from hoop_graph.contract import DIAGNOSTICS, POLE_EFFORT_CMD, POLE_JOINT_STATES
from hoop_graph.msg_conv import joint_state
from hoop_graph.testing import GraphPeer, fresh_domain_id, start_node, stop_node, write_params
from sensor_msgs.msg import JointState

from hoop_core import HoopPoleModel, Params
from hoop_core.plant import PLANT_DT, ModelPlant
from hoop_core.scenario import initial_state

T_NS = 5_000_000
pytestmark = pytest.mark.slow


def test_bad_commands_are_dropped_and_counted(tmp_path):
    domain = fresh_domain_id()
    peer = GraphPeer(domain, subscribe={POLE_JOINT_STATES: JointState,
                                        DIAGNOSTICS: DiagnosticArray},
                     publish={POLE_EFFORT_CMD: JointState})
    params = write_params(tmp_path / "params.yaml", {
        "wait_for_subscribers": "/pole/joint_states:1", "command_timeout": 30.0,
        "duration": 1.0, "diagnostics_period": 0.1})
    proc = start_node("hoop_sim.sim_node", params, domain)
    try:
        model = HoopPoleModel(Params.paper(), "xy_rxry")
        names = model.pole_names
        q, nu = initial_state(model)
        assert peer.wait_for(lambda: peer.received(POLE_JOINT_STATES), 60.0), "no first state"
        assert peer.wait_matched(10.0)

        def states() -> int:
            return len(peer.received(POLE_JOINT_STATES))

        u = np.array([1.0, -2.0, 0.5, 0.25])
        peer.publish(POLE_EFFORT_CMD, joint_state(0, names, effort=u))
        assert peer.wait_for(lambda: states() == 2, 10.0)
        for bad in (joint_state(T_NS, names, effort=np.array([math.nan, 0.0, 0.0, 0.0])),
                    joint_state(T_NS, ["x", "y", "z", "alpha1"], effort=u),
                    joint_state(9 * T_NS, names, effort=u),  # from the future
                    joint_state(0, names, effort=u),  # duplicate of tick 0
                    joint_state(T_NS - 1, names, effort=u)):  # off the tick grid
            peer.publish(POLE_EFFORT_CMD, bad)
        time.sleep(0.5)
        assert states() == 2, "a bad command moved the plant"
        peer.publish(POLE_EFFORT_CMD, joint_state(T_NS, names, effort=2 * u))
        assert peer.wait_for(lambda: states() == 3, 10.0)
        plant = ModelPlant(model, PLANT_DT)  # hoop_sim's default plant_dt
        plant.reset(q, nu)
        plant.advance(u, 0.005)
        step = plant.advance(2 * u, 0.005)
        assert np.array_equal(peer.received(POLE_JOINT_STATES)[-1].position, step.q[5:])

        expected = {f"dropped {POLE_EFFORT_CMD} {reason}": "1"
                    for reason in ("non_finite", "names", "future", "duplicate", "off_grid")}

        def counted() -> bool:
            status = [s for d in peer.received(DIAGNOSTICS) for s in d.status
                      if s.name == "hoop_sim"]
            values = {kv.key: kv.value for kv in status[-1].values} if status else {}
            return all(values.get(k) == v for k, v in expected.items())

        assert peer.wait_for(counted, 5.0)
        assert proc.poll() is None
    finally:
        code, output = stop_node(proc)
        peer.close()
    assert code == 0, output
