"""Where the arm's psi error on the camera comes from (issue #18, TALOS's arm): one start
of the arm's vision studies (studies/arm_vision_noise3.yaml's fixed launch) run with the
truth samples and with the camera at given pixel noises, the estimate's errors and the
true hoop state saved per tick.

Per run it prints, over the last 5 s: the largest |psi| (SPEC §8's tail bound 0.01 rad),
the mean and RMS of the estimate's psi, phi, z_o errors, and the mean of the true psi
(a bias shows as mean ~ RMS); `--out DIR` saves t, q, nu, hoop_estimate_error per run
(npz) for the figures of docs/vision.md.

Run: .venv/bin/python bench/camera_arm_psi.py [--truth] --noise 0 3 --seeds 0 1 [--model-pole]
     [--out runs/arm-psi]
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

import numpy as np

from hoop_core.arm.closed_loop import run_arm_closed_loop
from hoop_core.arm.feasibility import ARM_SCENARIOS, DEFAULT_ARM_SCENARIO
from hoop_core.model import HoopPoleModel
from hoop_core.sweep.spec import load_spec
from hoop_core.vision.sensor import CameraConfig

SPEC = Path(__file__).resolve().parents[1] / "studies" / "arm_vision_noise3.yaml"


def run(estimator: str, noise: float, duration: float, seed: int, out: Path | None,
        measured_pole: bool) -> None:
    scenario = ARM_SCENARIOS[DEFAULT_ARM_SCENARIO]
    fixed = {k: v for k, v in load_spec(SPEC).fixed.items() if k != "pixel_noise"}
    start = scenario.initial_state(HoopPoleModel(scenario.params, "xy_rxry"), fixed)
    camera = CameraConfig(pixel_noise=noise) if estimator == "camera" else None
    arm_run = run_arm_closed_loop(scenario, duration, start, estimator=estimator,
                                  camera=camera, seed=seed, measured_pole=measured_pole)
    r = arm_run.run
    err = np.asarray(r.extra["hoop_estimate_error"], dtype=float).reshape(-1, 7)
    tail = r.t >= r.t[-1] - 5.0
    psi = r.q[:, 1]
    label = f"{estimator}" + (f" {noise} px seed {seed}" + ("" if measured_pole else " model-pole")
                              if estimator == "camera" else "")
    print(f"{label}: {r.stop_reason}, wall {arm_run.wall_time:.0f} s; last 5 s: "
          f"|psi| max {np.abs(psi[tail]).max():.2e}, psi mean {psi[tail].mean():+.2e}; "
          f"estimate error mean/RMS psi {err[tail, 1].mean():+.2e}/"
          f"{np.sqrt(np.mean(err[tail, 1] ** 2)):.2e}, "
          f"z_o {err[tail, 2].mean():+.2e}/{np.sqrt(np.mean(err[tail, 2] ** 2)):.2e}, "
          f"phi {err[tail, 4].mean():+.2e}/{np.sqrt(np.mean(err[tail, 4] ** 2)):.2e}, "
          f"psi_dot {err[tail, 6].mean():+.2e}/{np.sqrt(np.mean(err[tail, 6] ** 2)):.2e}",
          flush=True)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        np.savez(out / f"{label.replace(' ', '_')}.npz", t=r.t, q=r.q, nu=r.nu, u=r.u,
                 err=err)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--noise", type=float, nargs="*", default=[0.5, 3.0], help="[px]")
    parser.add_argument("--truth", action="store_true", help="also the truth samples")
    parser.add_argument("--duration", type=float, default=30.0, help="[s]")
    parser.add_argument("--seeds", type=int, nargs="*", default=[0])
    parser.add_argument("--model-pole", action="store_true",
                        help="the camera's prediction under the model's pole (before the fix)")
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    logging.getLogger("hoop_core.arm.inertia_shaping").setLevel(logging.ERROR)
    if args.truth:
        run("truth_samples", 0.0, args.duration, 0, args.out, True)
    for noise in args.noise:
        for seed in args.seeds:
            run("camera", noise, args.duration, seed, args.out, not args.model_pole)


if __name__ == "__main__":
    main()
