"""hoop_control's first ticks on the arm, ROS-free (issue #16): the wall time of each of the
first --ticks ticks of the node's per-tick work (the arm's forward kinematics, the camera
estimator, the control tick, the shaping QP, the command and estimate messages), fed the
steady orbit's start (joints held, no frames), in a fresh process, with or without the
warm-up (`hoop_control.warmup`: --warm) run on a spare copy first. Run each variant in
its own process (what is warm is the process's):

  .venv/bin/python bench/warmup_ticks.py           # cold
  .venv/bin/python bench/warmup_ticks.py --warm    # after the warm-up

Prints the per-tick times [ms] and the first tick's torques (the same with and without
the warm-up: the real tick is untouched).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import yaml
from hoop_graph.msg_conv import joint_state
from hoop_graph.params import COMMON_SPECS, check_config, default_config_files

from hoop_control import control_node
from hoop_control.warmup import warm_up
from hoop_core.estimation.camera_estimator import handover_prior
from hoop_core.model import HoopPoleModel


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--warm", action="store_true", help="run the warm-up first")
    parser.add_argument("--ticks", type=int, default=25)
    args = parser.parse_args()
    values: dict = {}
    for path in default_config_files("hoop_control"):
        for block in yaml.safe_load(path.read_text()).values():
            values.update(block["ros__parameters"])
    values.update(plant="talos_arm", mode="realtime")
    s = control_node.ControlSettings.from_params(
        check_config([*COMMON_SPECS, *control_node.SPECS], values))
    prior = s.arm.orbit_prior()
    real = s.tick_parts(prior)
    q0, nu0 = s.arm.orbit_start(real.arm.controller.arm)
    q, v = q0[5:], nu0[2:]
    if args.warm:
        nominal = (prior[0][:5], prior[0][5:])
        spare = s.tick_parts(handover_prior(*nominal),
                             HoopPoleModel(s.model.params, s.model.carrier))
        took = warm_up(spare, nominal, q, v, s.ticks_per_frame, values["warmup_ticks"])
        print(f"warm-up: {values['warmup_ticks']} dry ticks in {took * 1e3:.0f} ms")
    times, first = [], None
    for k in range(args.ticks):
        started = time.perf_counter()
        real.arm.wrench(k, np.zeros(6))
        q_p, qp_dot = real.arm.joints(k, q, v)
        real.estimator.pole(k, q_p)
        result = real.tick.step(k, q_p, qp_dot)
        shaped = real.arm.torques(k, result.out.u)
        real.tick.applied(shaped.u_applied)
        joint_state(k * s.period_ns, real.arm.joint_names, effort=shaped.tau)
        control_node.contact_estimate(k * s.period_ns, result.estimate, result.q_est,
                                      result.nu_est, s.model)
        times.append((time.perf_counter() - started) * 1e3)
        first = shaped.tau if first is None else first
    print(("warm" if args.warm else "cold") + " ticks [ms]: "
          + " ".join(f"{t:.2f}" for t in times))
    print(f"tick 0 torques [N m]: {first.tolist()}")


if __name__ == "__main__":
    main()
