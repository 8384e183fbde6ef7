"""Simulator node for the robotic hula-hoop (hoop-pole plant, /clock, ground truth)."""
