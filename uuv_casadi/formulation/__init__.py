"""The per-phase incremental QLPV-MPC problem: specification and Opti/QP formulation."""
