"""Running beyond one machine on Dask distributed (the optional extra ``wmds[dask]``).

* :mod:`.cluster` -- parse ``--scheduler`` (``tcp://HOST:PORT`` or ``local:N``) and connect a
  :class:`distributed.Client` to an existing cluster or a new ``LocalCluster``.
* :mod:`.sweep` -- the runs of a sweep (and of ``wmds regress``) as Dask tasks, files of each
  run brought back over the network and written on the submitting machine.
* :mod:`.remote_job` -- a service job as a Dask task: frames and artifacts go back to the API
  over a per-job authenticated WebSocket (:mod:`wmds_service.jobs.dask_backend` is the API side).

Nothing here is imported unless ``--scheduler`` or ``WMDS_DASK_SCHEDULER`` is given.
"""
