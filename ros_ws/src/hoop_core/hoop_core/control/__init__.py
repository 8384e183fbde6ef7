"""Controllers of the robotic hula-hoop (pole stabilisation, hoop motion)."""
