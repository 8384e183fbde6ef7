# Default ROS 2 parameters of the hoop_sim node(s), for --ros-args --params-file.
# Placeholder: the node owner fills it in (one "<node_name>: ros__parameters:" block per node).
# Installed to share/hoop_sim/config/ (colcon build, and the .venv by scripts/setup.sh).
# SPEC section 6: every node runs on sim time.
/**:
  ros__parameters:
    use_sim_time: true
