"""Vision emulator node for the robotic hula-hoop (50 Hz noisy hoop pose)."""
