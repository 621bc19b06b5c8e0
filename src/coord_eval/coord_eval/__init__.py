"""Evaluation of a run against the simulator's own state: the evaluator, report, CSV, plots, from the run's bag."""
