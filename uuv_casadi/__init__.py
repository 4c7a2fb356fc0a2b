"""uuv_casadi: QLPV-MPC docking of a UUV onto a moving mother ship.

The package is layered, and data flows one way (README's architecture table; checked by
tests/test_layers.py): errors / config / frames -> model -> scheduling -> discretisation
-> formulation -> codegen -> controller -> guidance -> mission -> scenario -> simulation
-> metrics -> plots -> reporting -> bench -> campaign -> cli.
"""

__version__ = "0.1.0"
