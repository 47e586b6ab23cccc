# Preconditioned heavy ball: v = beta v + alpha AMG(F), y += v (each cell's move clamped or
# the whole step scaled to maxstep r0), the AMG rebuilt every `reuse` iterations; counts
# force evaluations to the relaxer's residual max_j |F_j| / (E r0^2) < 1e-4.
#   phb.py N|STATE.bin:MODE alpha beta reuse maxstep [bulk]
# N: bench_mech's blob after its growth step; STATE.bin:0 the growth step of a saved
# bench_clone state (skin 0.3), :1 a division step after it.  env RESTART=jump|grad,
# CLAMP=global|cell, REG=mu (A + mu diag(row sums)), MAXIT, PREC=vcycle|add2 (add2: F / row-sum
# bound plus the coarse correction of the hierarchy, additively).
import os
import sys, time, numpy as np
from amg import *
n = int(sys.argv[1]) if sys.argv[1].isdigit() else sys.argv[1]; alpha = float(sys.argv[2]); beta = float(sys.argv[3]); reuse = int(sys.argv[4]); maxstep = float(sys.argv[5])
bulk = int(sys.argv[6]) if len(sys.argv) > 6 else 1
t0 = time.time(); S = Sys(n); print('n', S.n, 'ADR iterations', S.adr, flush=True)
y = S.y.copy(); f = S.F(y); r = S.res(f); print('entry residual', r)
S.nf = 0; k = 0; setups = 0; v = np.zeros_like(y); lv = None
t0 = time.time(); hist = []
while r >= 1e-4 and k < int(__import__('os').environ.get('MAXIT', '3000')):
    if lv is None or k % reuse == 0:
        A, X = S.gn_matrix(y, bulk=bool(bulk)); Ap, _ = S.gn_matrix(y, bulk=False)
        if not bulk: A = A * 3.0
        mu_reg = float(os.environ.get('REG', '0'))
        if mu_reg > 0:
            A = (A + mu_reg * sp.diags(np.asarray(abs(A).sum(1)).ravel())).tocsr()
        lv = sa_setup(A, X, Agraph=Ap, verbose=False); setups += 1
    if os.environ.get('PREC', 'vcycle') == 'add2':
        # additive two-level: Jacobi on the row-sum bound (ADR's mass) + coarse correction
        if k % reuse == 0 or 'rowsum_' not in globals():
            globals()['rowsum_'] = np.asarray(abs(lv[0].A).sum(1)).ravel()
        z = f / rowsum_ + lv[0].P @ vcycle(lv, lv[0].R @ f, 1)
    else:
        z = vcycle(lv, f)
    v = beta * v + alpha * z
    if os.environ.get('CLAMP', 'global') == 'global':
        dm = np.sqrt((v.reshape(-1, 3) ** 2).sum(1)).max() / 1e-5
        if dm > maxstep: v *= maxstep / dm
    else:
        dc = np.sqrt((v.reshape(-1, 3) ** 2).sum(1)) / 1e-5
        sc = np.minimum(1.0, maxstep / np.maximum(dc, 1e-300))
        v = (v.reshape(-1, 3) * sc[:, None]).ravel()
    y = y + v
    f2 = S.F(y); r2 = S.res(f2)
    rs = __import__('os').environ.get('RESTART', 'jump')
    if rs == 'jump' and r2 > 2 * r and beta > 0: v[:] = 0   # restart momentum on a jump up
    if rs == 'grad' and f2 @ v < 0: v[:] = 0; nrest = globals().get('nrest', 0) + 1; globals()['nrest'] = nrest
    f, r = f2, r2; k += 1; hist.append(r)
    if k % 10 == 0: print('it %d residual %.3e' % (k, r), flush=True)
print('restarts', globals().get('nrest', 0), 'iterations', k, 'AMG setups', setups, 'rebuilds', L.h_rebuilds(), 'final', r, '%.1fs' % (time.time() - t0))
