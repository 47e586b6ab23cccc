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
n = int(sys.argv[1]) if sys.argv[1].isdigit() else sys.argv[1]
alpha, beta = float(sys.argv[2]), float(sys.argv[3])
reuse, maxstep = int(sys.argv[4]), float(sys.argv[5])
bulk = int(sys.argv[6]) if len(sys.argv) > 6 else 1
restart, clamp = os.environ.get('RESTART', 'jump'), os.environ.get('CLAMP', 'global')
prec, mu_reg = os.environ.get('PREC', 'vcycle'), float(os.environ.get('REG', '0'))
maxit = int(os.environ.get('MAXIT', '3000'))
S = Sys(n); print('n', S.n, 'ADR iterations', S.adr, flush=True)
y = S.y.copy(); f = S.F(y); r = S.res(f); print('entry residual', r)
S.nf = 0; k = 0; setups = 0; restarts = 0; v = np.zeros_like(y); lv = None
t0 = time.time()
while r >= 1e-4 and k < maxit:
    if lv is None or k % reuse == 0:
        Ap, Ab, X = S.gn_matrix(y)                  # the pair part is the aggregation graph
        # without the bulk term, 3x the pair matrix stands in for the missing stiffness
        A = (Ap + Ab).tocsr() if bulk else 3.0 * Ap
        if mu_reg > 0:
            A = (A + mu_reg * sp.diags(np.asarray(abs(A).sum(1)).ravel())).tocsr()
        lv = sa_setup(A, X, Agraph=Ap, verbose=False); setups += 1
        rowsum = np.asarray(abs(lv[0].A).sum(1)).ravel()
    if prec == 'add2':
        # additive two-level: Jacobi on the row-sum bound (ADR's mass) + coarse correction
        z = f / rowsum + lv[0].P @ vcycle(lv, lv[0].R @ f, 1)
    else:
        z = vcycle(lv, f)
    v = beta * v + alpha * z
    moves = np.sqrt((v.reshape(-1, 3) ** 2).sum(1)) / 1e-5
    if clamp == 'global':
        if moves.max() > maxstep: v *= maxstep / moves.max()
    else:
        v = (v.reshape(-1, 3) * np.minimum(1.0, maxstep / np.maximum(moves, 1e-300))[:, None]).ravel()
    y = y + v
    f2 = S.F(y); r2 = S.res(f2)
    if (restart == 'jump' and r2 > 2 * r and beta > 0) or (restart == 'grad' and f2 @ v < 0):
        v[:] = 0; restarts += 1                     # momentum restarted
    f, r = f2, r2; k += 1
    if k % 10 == 0: print('it %d residual %.3e' % (k, r), flush=True)
print('restarts', restarts, 'iterations', k, 'AMG setups', setups, 'rebuilds', L.h_rebuilds(), 'final', r, '%.1fs' % (time.time() - t0))
