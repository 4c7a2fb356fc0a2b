"""The shipped example files as package data: ``configs/`` and ``models/`` of the checkout,
mapped by pyproject's package-dir to `uuv_casadi.examples.configs` and
`uuv_casadi.examples.models`. Side by side here as in the checkout, so a shipped config's
``vehicle: ../models/...`` resolves in an installed wheel as in a source tree. Holds no code."""
