import numpy as np
r = np.load("/tmp/s5alloc2/rep_int.npz")
W, U, UREF, path = r["W"], r["U"], r["UREF"], r["path"]
ex = U.max(1)/UREF.max(1) - 1
ex[path != 2] = 0
np.set_printoptions(precision=4, suppress=False, linewidth=150)
for k in [7540, 7550, 7552, 7553, 7560]:
    print(k, path[k], "W", W[k], "U", U[k], "UREF", UREF[k], "ex", ex[k])
s = (path == 2)
bad = s & (ex > 0.01)
ok = s & (ex <= 0.01)
print("weights at floor (min W <= 1.0001e-6): bad", (W[bad].min(1) <= 1.0001e-6).mean(), " ok", (W[ok].min(1) <= 1.0001e-6).mean())
print("number of floored weights, bad:", np.bincount((W[bad] <= 1.0001e-6).sum(1), minlength=4), "ok:", np.bincount((W[ok] <= 1.0001e-6).sum(1), minlength=4))
