"""ROS plumbing shared by the nodes: parameters, message conversion, QoS, process entry."""
