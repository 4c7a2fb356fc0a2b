"""Symbolic CasADi models: vehicle, thrusters, currents, mother ship."""
