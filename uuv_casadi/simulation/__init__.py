"""Simulation: the closed-loop docking mission, the true-state tracking run, the step test."""
