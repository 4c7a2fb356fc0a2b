"""Controllers: the per-phase MPC and the paper's PID baseline."""
