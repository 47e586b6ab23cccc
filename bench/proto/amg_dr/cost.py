# Time of a V-cycle, an AMG setup and a product with A against one reference force
# evaluation (fol_peri_forces), with and without the bulk term.   cost.py N
import sys, time, numpy as np
from amg import *
S = Sys(int(sys.argv[1]), adr=False)
y = S.y.copy(); f = S.F(y)
def tm(fn, k=5):
    t = time.time()
    for _ in range(k): fn()
    return (time.time() - t) / k
tf = tm(lambda: S.Ffrozen(y))
for bulk in [1, 0]:
    Ap, Ab, X = S.gn_matrix(y)
    A = (Ap + Ab).tocsr() if bulk else Ap
    ta = tm(lambda: S.gn_matrix(y), 2)
    ts = tm(lambda: sa_setup(A, X, Agraph=Ap, verbose=False), 1)
    lv = sa_setup(A, X, Agraph=Ap, verbose=(bulk == 1))
    tv = tm(lambda: vcycle(lv, f))
    tsp = tm(lambda: A @ f, 10)
    nnz = sum(l.A.nnz for l in lv) + sum(l.P.nnz for l in lv[:-1])
    print('bulk', bulk, 'force(ref CSR, 1 thread) %.4f s; A spmv %.4f; V-cycle %.4f (%.1f forces); assembly %.3f; SA setup %.3f (%.1f forces); hierarchy nnz per cell %.0f (%.0f B/cell as float+int32)'
          % (tf, tsp, tv, tv / tf, ta, ts, ts / tf, nnz / S.n, nnz / S.n * 8))
