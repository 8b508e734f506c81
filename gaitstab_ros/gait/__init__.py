"""Gait geometry shared by the simulator, the predictor and the lab: base of support, margins, labels."""
