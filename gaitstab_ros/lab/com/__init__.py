"""Offline tools of the CoM estimator: evaluation (Table II), benchmark, synthetic scenes."""
