"""Experiments: evaluation, ablations and figures."""
