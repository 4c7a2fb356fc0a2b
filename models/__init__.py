"""The shipped vehicle and mother-ship files as package data (`uuv_casadi.example_models`,
mapped here by pyproject's package-dir); `uuv-casadi examples DIR` writes them out."""
