"""Simulated vehicles, radio and world that stand in for the hardware."""
