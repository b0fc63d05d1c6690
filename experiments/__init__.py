"""Experiment pipelines that reproduce the paper's evaluations (one sub-package per environment)."""
