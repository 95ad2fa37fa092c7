"""Studies over many runs: compare, results, campaigns and DP capability."""
