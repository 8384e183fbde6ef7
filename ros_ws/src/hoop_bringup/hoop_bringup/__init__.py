"""Bringup of the robotic hula-hoop ROS graph: recorder node, bag tools, DDS housekeeping."""
