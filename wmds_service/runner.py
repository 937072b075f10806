"""Run one job into an output folder: the function the CLI, sweeps and the service call.

Contract (stable; used by ``api/`` and ``wmds_service/jobs``):

``run_to_directory(scenario, setup, out_dir, *, duration_s=None, params=None, on_sample=None,
sample_every=20, seed=0) -> dict``
    Runs ``scenario`` with control ``setup`` through MCA -> MC -> plant, writes
    ``metrics.json``, ``run.mcap`` and PNG plots into ``out_dir`` (created if needed), and
    returns the metrics dict (the content of metrics.json). ``params`` maps dotted parameter
    keys (``tire.cornering_stiffness_scale``) to numbers. ``on_sample(frame: dict)`` is called
    every ``sample_every`` simulation steps with a frame of plain floats:
    ``seq, t, ax_ref, ay_ref, yaw_acc_ref, ax, ay, yaw_acc, x, y, psi, roll_tilt, pitch_tilt``.
    Bad names/values raise :class:`wmds_service.errors.InputError` (a ValueError) whose
    ``field`` names the offending field and ``choices`` lists valid names where that applies.
"""
