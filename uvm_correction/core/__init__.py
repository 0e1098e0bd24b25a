"""ROS-free core: frames, correction, trajectory, arm, actuators, metrics, simulator."""
