"""The shipped scenarios as package data (`uuv_casadi.examples.configs`, mapped here by
pyproject's package-dir); `uuv-casadi examples DIR` writes them out. Never imported."""
