"""Test doubles of the ros2_control controllers ``ipk`` commands (types, QoS, joint order, rates)."""
