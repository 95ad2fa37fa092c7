"""Scoring of DPS runs: metrics, station keeping, estimation, statistics and plots."""
