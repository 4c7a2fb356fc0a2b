"""The shipped scenarios as package data (`uuv_casadi.example_configs`, mapped here by
pyproject's package-dir); `uuv-casadi examples DIR` writes them out. Never imported."""
