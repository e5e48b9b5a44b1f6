"""Policies that leave the lab: ONNX export and a torch-free runner."""
