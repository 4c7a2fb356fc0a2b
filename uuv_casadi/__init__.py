"""uuv_casadi: QLPV-MPC docking of a UUV onto a moving mother ship.

The package is layered, and data flows one way:
model -> scheduling -> discretisation -> formulation -> codegen -> controller
-> mission -> simulation -> metrics / plots / cli.
"""

__version__ = "0.1.0"
