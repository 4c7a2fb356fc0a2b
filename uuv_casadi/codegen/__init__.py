"""Code generation: per-phase step Functions -> C sources, compiled libraries, exports."""
