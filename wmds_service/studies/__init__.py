"""Studies built on many runs: sweeps, the paper reproduction, PI tuning, the bench and the
scenarios report.

Each module is a library the matching ``wmds`` command (:mod:`wmds_service.cli`) calls:
:mod:`~wmds_service.studies.sweep` (grids in worker processes, with
:mod:`~wmds_service.studies.worker_preload` for its fork server),
:mod:`~wmds_service.studies.reproduce` (paper §4), :mod:`~wmds_service.studies.tuning` (PI gains),
:mod:`~wmds_service.studies.bench` (speed and memory of one run) and
:mod:`~wmds_service.studies.scenarios_report` (every scenario's errors and workspace).
"""
