"""The shipped vehicle and mother-ship files as package data (`uuv_casadi.examples.models`,
mapped here by pyproject's package-dir); `uuv-casadi examples DIR` writes them out."""
