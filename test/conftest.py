"""Test-wide fixtures: DDS confined to this machine, one private domain per session."""

from __future__ import annotations

import os
import tempfile

# Set before any test imports rclpy: Fast DDS reads these at rclpy.init().
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_STATIC_PEERS", None)
os.environ["ROS_DOMAIN_ID"] = str(1 + os.getpid() % 100)
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
os.environ.setdefault("ROS_LOG_DIR", os.path.join(tempfile.gettempdir(), "uvm_correction_test_ros_log"))
os.environ.setdefault("MPLBACKEND", "Agg")
