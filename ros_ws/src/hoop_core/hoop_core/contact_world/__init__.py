"""An independent contact-physics cross-check of the rolling model (issue #9): MuJoCo.

The paper's model assumes pure rolling (no slip, no spin about the contact normal) and
builds it into its coordinates. Here the same hoop and pole are simulated as rigid bodies
in MuJoCo: a free hoop made of a ring of thin capsules touching a capsule pole under
friction, where nothing knows the constraints. Agreement of the two is evidence that the
model's dynamics are right and that rolling is what friction actually produces.

- `scene`: the MJCF built from `Params` and a `ContactWorldConfig`, the `ContactWorld`
  simulator (fixed pole, a pole driven kinematically along q_p(t), or a dynamic pole under
  generalized forces) and its contact diagnostics (slip velocity, spin about the normal);
- `state`: model state (q, nu) <-> world poses and twists of hoop and pole (backward
  through `hoop_core.estimation.inverse_kinematics`), MuJoCo's freejoint layout, the
  hoop's energy;
- `crosscheck`: the model's reference motions (locked pole, replayed pole inputs) and
  the comparison of MuJoCo against them;
- `plant`: `MujocoPlant`, the contact world as the closed loop's plant
  (`hoop_core.plant.Plant`): the dynamic pole under the commanded u, the state read back
  as the model's, contact loss detected with a reason.
"""
