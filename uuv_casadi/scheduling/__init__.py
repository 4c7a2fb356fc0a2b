"""Quasi-LPV scheduling of the controller model."""
