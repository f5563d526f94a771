"""Shared names, frames, pulse limits and the robot-file loader of the Trident stack (pure)."""
