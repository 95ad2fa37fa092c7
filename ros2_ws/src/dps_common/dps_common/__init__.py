"""Shared helpers of the DPS suite nodes (parameters, topics and QoS, node entry point)."""
