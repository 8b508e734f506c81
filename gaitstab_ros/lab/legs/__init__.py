"""Offline tools of the leg tracker: evaluation, metrics, benchmark, real scans, synthetic scans, baseline."""
