import sys, numpy as np
from wmds_service.control.allocation import DISTRIBUTE_WORK, distribute_forces, wheel_loads
from wmds_service.control.layout import C
z = np.load(sys.argv[1]); c = z["c"]
m = c[C.MASS]; wx = c[C.WHEEL_X:C.WHEEL_X+3].copy(); wy = c[C.WHEEL_Y:C.WHEEL_Y+3].copy()
it = int(c[C.ALLOC_IT]); mu = c[C.MU_LIM]
N = len(z["ax"])
fz = np.empty(3); f = np.empty(6); work = np.empty(DISTRIBUTE_WORK)
w = np.zeros(3); nu = np.zeros(3)
W = np.zeros((N, 3)); NU = np.zeros((N, 3)); U = np.zeros((N, 3)); UREF = np.zeros((N, 3)); FZ = np.zeros((N,3))
FD = np.zeros((N,3)); path = np.zeros(N, int)
for k in range(N):
    wheel_loads(z["ax"][k], z["ay"][k], m, c[C.G], c[C.H_CG], c[C.LOAD_INV:C.LOAD_INV+9], fz)
    FZ[k] = fz
    warm_nu = np.abs(nu).sum() > 0
    distribute_forces(m*z["ax"][k], m*z["ay"][k], c[C.IZZ]*z["yaw"][k], fz, wx, wy, it, mu, f, w, work, nu, int(sys.argv[3]) if len(sys.argv) > 3 else 0)
    path[k] = 0 if warm_nu and np.abs(nu).sum() > 0 else (1 if np.abs(nu).sum() > 0 else 2)
    W[k] = w; NU[k] = nu
    FD[k] = np.hypot(f[0::2], f[1::2]); U[k] = FD[k] / fz
    f2 = np.empty(6)
    distribute_forces(m*z["ax"][k], m*z["ay"][k], c[C.IZZ]*z["yaw"][k], fz, wx, wy, 30, 10.0, f2, np.zeros(3), work)
    UREF[k] = np.hypot(f2[0::2], f2[1::2]) / fz
print("max |FD - fdem| N", np.abs(FD - z["fdem"]).max())
np.savez(sys.argv[2], W=W, NU=NU, U=U, UREF=UREF, FZ=FZ, path=path)
ex = U.max(1)/UREF.max(1) - 1
valid = (UREF.max(1) > 1e-6) & (UREF.max(1) <= mu)
ex[~valid] = 0
print("steps >1%", (ex > 0.01).sum(), "largest", ex.max(), "at", ex.argmax())
for p in range(3):
    s = path == p
    print("path", p, "steps", s.sum(), ">1%", (ex[s] > 0.01).sum())
