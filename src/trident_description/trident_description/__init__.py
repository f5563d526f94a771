"""Trident Climber's URDF, TF and visualization, from the one robot file."""
