"""rclpy nodes, one executable each (see setup.py)."""
