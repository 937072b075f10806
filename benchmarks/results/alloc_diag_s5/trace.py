import numpy as np
from wmds_service.control.allocation import wheel_loads, MIN_WEIGHT_RATIO
from wmds_service.control.layout import C
z = np.load("/tmp/s5alloc2/hwenv-intersection.npz"); c = z["c"]; r = np.load("/tmp/s5alloc2/rep_int.npz")
m = c[C.MASS]; wx = c[C.WHEEL_X:C.WHEEL_X+3]; wy = c[C.WHEEL_Y:C.WHEEL_Y+3]
k = 7553
fz = np.empty(3); wheel_loads(z["ax"][k], z["ay"][k], m, c[C.G], c[C.H_CG], c[C.LOAD_INV:C.LOAD_INV+9], fz)
b = np.array([m*z["ax"][k], m*z["ay"][k], c[C.IZZ]*z["yaw"][k]])
A = [np.array([[1,0],[0,1],[-wy[i], wx[i]]]) for i in range(3)]
def run(cw, n, norm="max", label=""):
    cw = cw.copy(); best = np.inf; bi = -1
    for j in range(n):
        G = sum(cw[i]*A[i]@A[i].T for i in range(3)); lam = np.linalg.solve(G, b)
        wv = [A[i].T@lam for i in range(3)]; u = np.array([cw[i]*np.linalg.norm(wv[i])/fz[i] for i in range(3)])
        if u.max() < best: best, bi, ub, cb = u.max(), j, u, cw.copy()
        cw = np.array([fz[i]/np.linalg.norm(wv[i]) for i in range(3)])
        if norm == "max":
            cw = np.maximum(cw/cw.max(), MIN_WEIGHT_RATIO)
        else:
            cw = np.clip(cw/np.median(cw), MIN_WEIGHT_RATIO, 1/MIN_WEIGHT_RATIO)
        if j in (0,1,2,3,5,10,20,30,50,100,1000,3999): print(f"{label} it {j:4d} util {u.round(4)} next weights {cw}")
    print(label, "best", best, "at iteration", bi, ub.round(4), "weights then", cb)
print("fz", fz, "b", b)
run(np.maximum(fz/fz.max(),0), 4000, "max", "cold")
run(r["W"][k-1], 4, "max", "warm(closed-loop weights)")
run(r["W"][k-1], 4000, "max", "warm 4000 it")
run(np.array([1e-6, 2e-6, 1.0]), 4000, "max", "warm from 1e-6,2e-6,1")
run(r["W"][k-1], 60, "median", "median-normalised from closed-loop weights")
