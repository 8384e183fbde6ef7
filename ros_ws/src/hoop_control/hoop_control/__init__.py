"""Controller node for the robotic hula-hoop (estimator, NPFL + periodic LQR)."""
