"""Measurements: benchmarks, and comparisons of inference modules on the same evidence."""
