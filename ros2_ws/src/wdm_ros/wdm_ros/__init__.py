"""Shared rclpy helpers for the WDM rig nodes (the only place that wraps rclpy idioms)."""
