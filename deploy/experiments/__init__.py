"""Experiments and their reports: sweeps over seeds, the paper's report, benchmarks, soaks."""
