"""Offline tools around the algorithms: evaluation, benchmarks, experiments, training, reports, real-recording
checks and synthetic test data (issue 17). Nothing in the algorithm packages imports from here."""
