"""Controllers of the robotic hula-hoop (pole stabilisation, hoop motion).

Equation index
--------------
Every numbered equation of the paper (paper/robotic_hula_hoop.md; SPEC §1-§3 correct its
typos) and the code that implements it, the model's equations included. An entry is
"(N)" or "(N)-(M)", what the equation is, then after "->" the functions and classes
(dotted paths) whose docstrings cite it; "no code" says why an equation has none.
`HoopController.step` (hoop_core.control.controller.HoopController.step) composes
(10), (14), (22) and (44) into one control step; `hoop_core.control.tick.ControlTick` runs
it once per control tick around the hoop estimator (or holds), for the offline loop and
the ROS node alike. test_equation_index.py checks that
every dotted name here resolves and that each one's docstring cites its equations.

Model (paper §II)

(1)-(2)  dynamics M_h qh_dd + c_h + T_h qp_dd = 0, M_p qp_dd + c_p + T_h^T qh_dd = u
         -> hoop_core.model.HoopPoleModel.terms, hoop_core.model.HoopPoleModel.mass_matrix,
            hoop_core.model.HoopPoleModel.forward_dynamics,
            hoop_core.symbolic_model.SymbolicHoopPoleModel.terms (independent derivation)
(3)-(5)  rolling constraints: theta_dot, z_o_dot, phi_dot per gamma_dot
         -> hoop_core.kinematics.rolling_rates, hoop_core.model.HoopPoleModel.qdot,
            hoop_core.symbolic_model.SymbolicHoopPoleModel.constraint_map
(6)-(8)  T_h^+ = T_h^T (T_h T_h^T)^-1, P_h = T_h^+ T_h, Q_h = I_m - P_h (SPEC §3: I_m)
         -> hoop_core.control.npfl.projector, hoop_core.control.npfl.Projector
(9)      M_h^-1 c_h, Brockett's condition: no code (a controllability remark of §II)

NPFL and backstepping (paper §III)

(10)     u = M_p (P_h u_p + Q_h u_q) -> hoop_core.control.npfl.pole_input
(11)     M_r qh_dd + c_r = -T_h u_p -> hoop_core.control.npfl.reduce_hoop_dynamics
(12)-(13) M_r = M_h - T_h M_p^-1 T_h^T, c_r = c_h - T_h M_p^-1 c_p
         -> hoop_core.control.npfl.reduce_hoop_dynamics,
            hoop_core.control.npfl.ReducedHoopDynamics
(14)     u_p = -T_h^+ (c_r + M_r v_p) -> hoop_core.control.npfl.npfl_u_p
(15)     qh_dd = v_p
         -> hoop_core.control.npfl.npfl_u_p,
            hoop_core.estimation.hoop_propagator.HoopStatePropagator.predict
(16)     xi = [z_o - z_od, -l_h s_phi, l_h c_phi s_psi]
         -> hoop_core.control.backstepping.backstepping_law,
            hoop_core.control.backstepping.BacksteppingOutput
(17)     xi_dot (in d/dt f_psi) -> hoop_core.control.backstepping.backstepping_law
(18)     eta = [gamma_dot - gamma_dot_d, psi_dot - f_psi]
         -> hoop_core.control.backstepping.backstepping_law,
            hoop_core.control.backstepping.BacksteppingOutput
(19)     f_psi, defined for |phi|, |psi| < pi/2
         -> hoop_core.control.backstepping.backstepping_law,
            hoop_core.control.backstepping.BacksteppingOutput,
            hoop_core.control.backstepping.HoopControlDomainError
(20)     xi_dot with (18) substituted: no code (a step of the proof; the law uses (17))
(21)     zeta = [xi; eta] -> hoop_core.control.proposition.zeta_norm
(22)     v_p = [-k_eta1 eta_1, d/dt f_psi - k_eta2 eta_2]
         -> hoop_core.control.backstepping.backstepping_law,
            hoop_core.control.backstepping.BacksteppingOutput

Proposition 3.1 (its proof)

(23)     A_xi -> hoop_core.control.proposition.proposition_3_1
(24)     A_xi^T P_xi + P_xi A_xi = -Q_xi -> hoop_core.control.proposition.proposition_3_1
(25)     V = xi^T P_xi xi + eta^T eta / 2: no code (the proof's Lyapunov function)
(26)     lambda_Vm ||zeta||^2 <= V <= lambda_VM ||zeta||^2
         -> hoop_core.control.proposition.proposition_3_1
(27)-(29) V_dot and its bounds: no code (steps of the proof)
(30)     V_dot <= -gamma_dot_d lambda_Qm ||zeta||^2 + c_eta1 + c_eta2
         -> hoop_core.control.proposition.proposition_3_1
(31)     the ultimate bound mu
         -> hoop_core.control.proposition.proposition_3_1,
            hoop_core.control.proposition.Proposition31
(32)     mu < sqrt(lambda_Vm / lambda_VM) l_h (both sides; the caller compares)
         -> hoop_core.control.proposition.proposition_3_1
(33)-(34) the contradiction that keeps zeta in B_r: no code (steps of the proof)

Pole stabilisation (paper §III)

(35)     zero dynamics qp_dd = f_p + P_h u_p + Q_h u_q (SPEC §3: f_p = -M_p^-1 c_p)
         -> hoop_core.control.zero_dynamics.zero_dynamics_acceleration
(36)-(37) nominal orbit q*, q_dot* -> hoop_core.control.zero_dynamics.nominal_state
(38)     pole orientation Rx(alpha1) Ry(alpha2)
         -> hoop_core.kinematics.pole_pose, hoop_core.model.FreePole,
            hoop_core.symbolic_model.pole_pose
(39)     x_dot = A(t) x + B(t) u_q, x = [q_p; qp_dot]
         -> hoop_core.control.zero_dynamics.linearize_zero_dynamics,
            hoop_core.control.zero_dynamics.PeriodicLinearization,
            hoop_core.model.StateParts.x,
            hoop_core.control.periodic_lqr.controllability_rank (its controllability)
(40)-(41) A(t) = [[0, I], [a21, a22]], B(t) = [0; Q_h] (SPEC §3)
         -> hoop_core.control.zero_dynamics.linearize_zero_dynamics,
            hoop_core.control.zero_dynamics.PeriodicLinearization
(42)-(43) a21 = d f_p / d q_p, a22 = d f_p / d qp_dot
         -> hoop_core.control.zero_dynamics.linearize_zero_dynamics
(44)     u_q = -Gamma^-1 B^T R x
         -> hoop_core.control.pole_lqr.PoleStabilizer.u_q,
            hoop_core.control.periodic_lqr.PeriodicRiccatiSolution
(45)     periodic Riccati equation for R(t), periodic and stabilizing
         -> hoop_core.control.periodic_lqr.solve_periodic_riccati,
            hoop_core.control.periodic_lqr.PeriodicRiccatiSolution,
            hoop_core.control.pole_lqr.PoleLqrDesign (its weights G, Gamma)

Contact (paper §III)

(46)     m_h l_h theta_dot^2 - m_h g0 > 0
         -> hoop_core.params.Params.min_contact_theta_dot,
            hoop_core.model.HoopPoleModel.contact_wrench (the contact force itself)
"""
