"""Identify a vehicle's hydrodynamics from a field log (`uuv-casadi identify`, docs/vehicles.md)."""
