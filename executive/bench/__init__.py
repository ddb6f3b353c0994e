"""Evaluation: ``python -m executive bench EXPERIMENT.yaml`` (docs/evaluation.md).

experiment.py (experiment files -> cells), episode.py (one trial in a worker), parallel.py (pool / Ray / progress),
fold_success.py (the fold-success rule), stats.py (the paper's metrics), report.py (results folder), policies.py
(extra policies through the component registry), cli.py (the subcommand).
"""
