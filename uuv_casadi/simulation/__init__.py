"""Simulation: the mother ship's motion and the closed-loop docking run."""
