"""Benchmarks of the needsrl world."""
