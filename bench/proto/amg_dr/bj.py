# PCG on the Gauss-Newton matrix with scalar Jacobi, 3x3-block Jacobi and the row-sum bound
# (ADR's mass) as preconditioners.   bj.py N|STATE.bin:MODE
import sys, numpy as np, scipy.sparse as sp, scipy.sparse.linalg as sla
from amg import *
S = Sys(sys.argv[1] if not sys.argv[1].isdigit() else int(sys.argv[1]), adr=False)
y = S.y.copy(); f = S.F(y)
Ap, Ab, X = S.gn_matrix(y)
A = (Ap + Ab).tocsr()
n = S.n
fp = f - np.repeat(f.reshape(-1,3).mean(0)[None], n, 0).ravel()
Ab = sp.bsr_matrix(A, blocksize=(3, 3))
# diagonal blocks
D = np.zeros((n, 3, 3))
for i in range(n):
    for p in range(Ab.indptr[i], Ab.indptr[i + 1]):
        if Ab.indices[p] == i: D[i] = Ab.data[p]
Dinv = np.linalg.inv(D)
rowabs = np.asarray(abs(A).sum(1)).ravel()
for name, mv in [('scalar diag', lambda r: r / A.diagonal()), ('3x3 blocks', lambda r: np.einsum('nij,nj->ni', Dinv, r.reshape(-1, 3)).ravel()),
                 ('row-sum bound', lambda r: r / rowabs)]:
    cnt = [0]
    def cb(xk): cnt[0] += 1
    x, info = sla.cg(A, fp, tol=1e-6, M=sla.LinearOperator(A.shape, matvec=mv), callback=cb, maxiter=5000)
    print(name, 'PCG iterations', cnt[0], info)
