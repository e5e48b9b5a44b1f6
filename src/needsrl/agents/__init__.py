"""Needs-guided agents: one network per robot and the runtime that runs them together."""
