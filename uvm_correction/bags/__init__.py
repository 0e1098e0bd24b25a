"""Bags: rosbag2 / MCAP reading and writing, repair, and visualisation topics."""
