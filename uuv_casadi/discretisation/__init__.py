"""ZOH / FOH discretisation of the (frozen) quasi-LPV model."""
