"""Scenario data shipped with the package (no code): SUMO networks, routes and configs in
``sumo/``, regression suites and their baselines in ``suites/``."""
