"""The export's templates as package data (`uuv_casadi.codegen.templates`, mapped here by
pyproject's package-dir): located by `uuv_casadi.data_folder`, never imported."""
