"""Benchmarks (``mocap bench``): each case timed against a baseline in the same run."""
