"""The in-memory closed loop of the DPS suite: scenarios, stages and run_core (no ROS)."""
