import sys, numpy as np
sys.path.insert(0, "benchmarks")
from wmds_service.control.layout import C, D
from wmds_service.control.params import SETUPS, build_control_vector
from wmds_service.runner import prepare_job, run_job
name = sys.argv[1]
params = {"hall.radius_m": 10.0} if False else {}
from alloc_spikes import traffic_arguments
setup, params, names = traffic_arguments("x", ["--scenarios", name])
job = prepare_job(name, setup, None, params)
result, _ = run_job(job)
d = np.asarray(result.diagnostics, dtype=float)
c = build_control_vector(job.control, job.plant, SETUPS[setup], full_scale=False)
np.savez(f"/tmp/s5alloc2/{name}.npz", ax=d[:, D.AX_CMD], ay=d[:, D.AY_CMD], yaw=d[:, D.YAW_ACC_CMD],
         fdem=d[:, D.F_DEM:D.F_DEM+3], c=c, dt=result.plant_params.solver.dt_s, setup=setup, params=str(params))
print(setup, params, len(d))
