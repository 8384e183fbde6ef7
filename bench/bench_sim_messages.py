"""What hoop_sim's messages cost per tick on TALOS's arm (issue #16), outside the graph: the
state's non-joint messages (the F/T reading, the two truth poses, /clock) built fresh per
tick against refilled in place (`out=`, hoop_graph.msg_conv), and the arm's /hoop/markers
(`hoop_sim.markers.SceneMarkers.update`, then rclpy's publish of the MarkerArray with no
subscriber: the message's conversion to C and its serialization). Best of --repeat
rounds of --n calls each [us].

Run: .venv/bin/python bench/bench_sim_messages.py [--n 2000] [--repeat 5]
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

import rclpy
from bench_core import batch_times_us  # bench/ is on sys.path when this script runs
from hoop_graph.msg_conv import pose_stamped, set_stamp, stamp, wrench_stamped
from rosgraph_msgs.msg import Clock
from visualization_msgs.msg import MarkerArray

from hoop_core.arm.arm_mode import ArmSetup
from hoop_core.arm.feasibility import DEFAULT_ARM_SCENARIO
from hoop_core.arm.plant import ArmTorquePlant
from hoop_sim.markers import SceneMarkers


def best_us(call: Callable[[], object], n: int, repeat: int) -> float:
    """The least mean time of one call [us] over `repeat` rounds of n calls."""
    call()
    return min(batch_times_us(call, n, repeat))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=2000)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    setup = ArmSetup.named(DEFAULT_ARM_SCENARIO)
    plant = ArmTorquePlant(setup.scenario.params, setup.make_arm())
    q = plant.reset(*setup.orbit_start(plant.arm)).q
    model, wrench = plant.model, plant.wrist_wrench
    hoop, pole = model.hoop_pose_world(q), model.pole_pose_world(q)

    def fresh() -> None:
        wrench_stamped(5, wrench)
        pose_stamped(5, *hoop)
        pose_stamped(5, *pole)
        Clock(clock=stamp(5))

    kept = (wrench_stamped(5, wrench), pose_stamped(5, *hoop), pose_stamped(5, *pole), Clock())

    def reused() -> None:
        wrench_stamped(5, wrench, out=kept[0])
        pose_stamped(5, *hoop, out=kept[1])
        pose_stamped(5, *pole, out=kept[2])
        set_stamp(kept[3].clock, 5)

    markers = SceneMarkers(model)
    rclpy.init()
    node = rclpy.create_node("bench_sim_messages")
    publisher = node.create_publisher(MarkerArray, "/bench_sim_messages/markers", 10)
    array = markers.update(q, 5)
    n, repeat = args.n, args.repeat
    print(f"TALOS's arm ({DEFAULT_ARM_SCENARIO}), best of {repeat} rounds [us per call]:")
    print(f"  wrench + 2 poses + clock, fresh per tick: {best_us(fresh, n, repeat):7.1f}")
    print(f"  wrench + 2 poses + clock, refilled:       {best_us(reused, n, repeat):7.1f}")
    print(f"  markers update ({len(array.markers)} markers):          "
          f"{best_us(lambda: markers.update(q, 5), n // 10, repeat):7.1f}")
    print(f"  markers publish:                          "
          f"{best_us(lambda: publisher.publish(array), n // 10, repeat):7.1f}")
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
