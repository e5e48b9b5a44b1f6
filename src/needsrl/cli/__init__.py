"""Command line of needsrl."""
