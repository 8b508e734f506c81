"""Offline tools of the stability predictor: datasets, training, experiments, baselines, metrics, reports."""
