"""Trajectory correction for a manipulator carried by a drifting underwater vehicle.

``uvm_correction.core`` is the ROS-free maths (plain numbers in and out);
``uvm_correction.ros`` holds the shared ROS plumbing and ``uvm_correction.nodes``
the thin rclpy nodes built on both.
"""
