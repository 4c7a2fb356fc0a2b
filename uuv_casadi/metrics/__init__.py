"""Metrics of docking runs (``metrics.json``)."""

from uuv_casadi.metrics.docking import MetricBands, compute_metrics, tracking_errors, write_metrics

__all__ = ["MetricBands", "compute_metrics", "tracking_errors", "write_metrics"]
