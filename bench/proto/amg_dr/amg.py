# Prototype (session 6, not part of folia): smoothed-aggregation AMG with the 6 rigid-body
# modes for the Gauss-Newton matrix of the LPS energy, on the forces of libfolia through
# helper.so (see README.md).  The Gauss-Newton matrix, from the peri.h energy
#   W_j = (K/2 - 5 mu/6) theta_j^2 + (15 mu / (2 m_j)) sum_k omega e_jk^2 dV_k,
# is A = sum_j dV_j [(K - 5 mu/3) g_j g_j^T + (15 mu/m_j) sum_k omega dV_k b_jk b_jk^T],
# g_j = d theta_j / dy, b_jk = d e_jk / dy (the tangent without its geometric part).
import ctypes, os, numpy as np, scipy.sparse as sp
L = ctypes.CDLL(os.path.join(os.path.dirname(os.path.abspath(__file__)), 'helper.so'))
dp = np.ctypeslib.ndpointer(np.float64, flags='C')
ip = np.ctypeslib.ndpointer(np.int32, flags='C')
L.h_blob.restype = ctypes.c_long
L.h_blob.argtypes = [ctypes.c_long, ctypes.c_double, ctypes.POINTER(ctypes.c_int), ctypes.c_int]
L.h_positions.argtypes = [dp]
L.h_load.restype = ctypes.c_long
L.h_load.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_double, ctypes.POINTER(ctypes.c_int)]
L.h_forces.argtypes = [dp, dp]
L.h_forces_frozen.argtypes = [dp, dp]
L.h_fscale.restype = ctypes.c_double
L.h_bonds.restype = ctypes.c_long
L.h_bonds.argtypes = [dp, ctypes.c_long, ip, ip, dp, dp, dp, dp, dp, ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_double)]

class Sys:
    def __init__(s, n, skin=0.5, adr=True):
        it = ctypes.c_int(0)
        if isinstance(n, str):
            path, mode = n.split(':')
            s.n = L.h_load(path.encode(), int(mode), skin, ctypes.byref(it))
        else:
            s.n = L.h_blob(n, skin, ctypes.byref(it), 1 if adr else 0)
        s.adr = it.value
        s.y = np.zeros(3 * s.n); L.h_positions(s.y)
        s.fscale = L.h_fscale()
        s.nf = 0
    def F(s, y):
        f = np.empty(3 * s.n); L.h_forces(np.ascontiguousarray(y), f); s.nf += 1; return f
    def Ffrozen(s, y):
        f = np.empty(3 * s.n); L.h_forces_frozen(np.ascontiguousarray(y), f); s.nf += 1; return f
    def res(s, f):
        return np.sqrt((f.reshape(-1, 3) ** 2).sum(1).max()) / s.fscale
    def gn_matrix(s, y):
        # the pair-spring part and the bulk part of the matrix (full: their sum), positions
        n = s.n
        Km = ctypes.c_double(); mu = ctypes.c_double()
        z = np.zeros(1); zi = np.zeros(1, np.int32)
        nb = L.h_bonds(y, 0, zi, zi, z, z, z, z, z, ctypes.byref(Km), ctypes.byref(mu))
        J = np.zeros(nb, np.int32); K = np.zeros(nb, np.int32); om = np.zeros(nb); xi = np.zeros(nb)
        u = np.zeros(3 * nb); m = np.zeros(n); dv = np.zeros(n)
        L.h_bonds(y, nb, J, K, om, xi, u, m, dv, ctypes.byref(Km), ctypes.byref(mu))
        Km = Km.value; mu = mu.value
        u = u.reshape(-1, 3)
        rows = np.repeat(np.arange(nb), 6)
        cols = np.concatenate([3 * K[:, None] + np.arange(3), 3 * J[:, None] + np.arange(3)], 1).ravel()
        vals = np.concatenate([u, -u], 1).ravel()
        B = sp.csr_matrix((vals, (rows, cols)), shape=(nb, 3 * n))
        w = dv[J] * 15 * mu * om * dv[K] / m[J]
        Ap = (B.T @ sp.diags(w) @ B).tocsr()
        S = sp.csr_matrix((3 * om * xi * dv[K] / m[J], (J, np.arange(nb))), shape=(n, nb))
        G = (S @ B).tocsr()
        Ab = (G.T @ sp.diags(dv * (Km - 5 * mu / 3)) @ G).tocsr()
        return Ap, Ab, y.reshape(-1, 3).copy()

def strength(A, b, theta=0.0):
    # node graph; with theta > 0 keep edges with ||A_ij||_F >= theta sqrt(||A_ii|| ||A_jj||)
    n = A.shape[0] // b
    Ab = sp.bsr_matrix(A, blocksize=(b, b))
    norms = np.sqrt((Ab.data ** 2).sum((1, 2)))
    Gm = sp.csr_matrix((norms, Ab.indices, Ab.indptr), shape=(n, n))
    d = Gm.diagonal()
    Gm = Gm.tocoo()
    keep = (Gm.row != Gm.col) & (Gm.data >= theta * np.sqrt(d[Gm.row] * d[Gm.col]))
    return sp.csr_matrix((np.ones(keep.sum()), (Gm.row[keep], Gm.col[keep])), shape=(n, n))

def aggregate(Gm):
    n = Gm.shape[0]
    ip, ix = Gm.indptr, Gm.indices
    agg = -np.ones(n, np.int64)
    na = 0
    for i in range(n):                  # pass 1: root + all free neighbours
        if agg[i] >= 0: continue
        nb = ix[ip[i]:ip[i + 1]]
        if (agg[nb] >= 0).any(): continue
        agg[i] = na; agg[nb] = na; na += 1
    for i in range(n):                  # pass 2: join a neighbouring aggregate
        if agg[i] >= 0: continue
        nb = ix[ip[i]:ip[i + 1]]
        a = agg[nb]; a = a[a >= 0]
        if len(a): agg[i] = -2 - a[0]
    m = agg <= -2; agg[m] = -2 - agg[m]
    for i in range(n):                  # pass 3: leftovers
        if agg[i] >= 0: continue
        nb = ix[ip[i]:ip[i + 1]]
        agg[i] = na
        for j in nb:
            if agg[j] < 0: agg[j] = na
        na += 1
    return agg, na

def tentative(agg, na, Bns, b):
    # Bns: (n*b, k) near-nullspace; per aggregate QR
    n = len(agg); k = Bns.shape[1]
    order = np.argsort(agg, kind='stable')
    rows, cols, vals = [], [], []
    Bc = np.zeros((na * k, k))
    starts = np.searchsorted(agg[order], np.arange(na + 1))
    for a in range(na):
        nodes = order[starts[a]:starts[a + 1]]
        idx = (b * nodes[:, None] + np.arange(b)).ravel()
        Q, R = np.linalg.qr(Bns[idx], mode='reduced')
        kk = Q.shape[1]
        rows.append(np.repeat(idx, kk)); cols.append(np.tile(k * a + np.arange(kk), len(idx))); vals.append(Q.ravel())
        Bc[k * a:k * a + kk] = R
    T = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n * b, na * k))
    return T, Bc

def rho_est(M, it=15):
    x = np.random.default_rng(1).standard_normal(M.shape[0])
    for _ in range(it):
        x = M @ x; nr = np.linalg.norm(x); x /= nr
    return nr

class Level: pass

def sa_setup(A, X, coarse=600, theta=0.0, smooth_w=4/3, cheb_deg=2, verbose=True, Agraph=None):
    n = A.shape[0] // 3
    c = X.mean(0); d = X - c
    Bns = np.zeros((3 * n, 6))
    for i in range(3): Bns[i::3, i] = 1
    # rotations: w x d
    Bns[0::3, 3] = 0;        Bns[1::3, 3] = -d[:, 2]; Bns[2::3, 3] = d[:, 1]
    Bns[0::3, 4] = d[:, 2];  Bns[1::3, 4] = 0;        Bns[2::3, 4] = -d[:, 0]
    Bns[0::3, 5] = -d[:, 1]; Bns[1::3, 5] = d[:, 0];  Bns[2::3, 5] = 0
    Bns[:, 3:] /= np.abs(d).max()
    levels = []; b = 3
    while True:
        lv = Level(); lv.A = A.tocsr(); lv.b = b
        Dinv = 1.0 / lv.A.diagonal()
        lv.Dinv = Dinv
        lv.rho = rho_est(sp.diags(Dinv) @ lv.A)
        levels.append(lv)
        if A.shape[0] <= coarse: break
        Gm = strength(Agraph if (Agraph is not None and b == 3) else A, b, theta)
        agg, na = aggregate(Gm)
        T, Bc = tentative(agg, na, Bns, b)
        P = (T - (smooth_w / lv.rho) * (sp.diags(Dinv) @ (lv.A @ T))).tocsr()
        lv.P = P; lv.R = P.T.tocsr()
        A = (lv.R @ lv.A @ P).tocsr()
        Bns = Bc; b = 6
        if verbose: print('  level', len(levels), 'n', lv.A.shape[0], 'nnz/row', lv.A.nnz / lv.A.shape[0], 'aggs', na, flush=True)
    lv = levels[-1]
    w, V = np.linalg.eigh(lv.A.toarray())
    inv = np.where(w > 1e-10 * w.max(), 1.0 / np.where(w > 0, w, 1), 0.0)
    lv.Cinv = (V * inv) @ V.T
    if verbose: print('  coarse', lv.A.shape[0], 'zero modes', (w <= 1e-10 * w.max()).sum(), flush=True)
    for lv in levels: lv.deg = cheb_deg
    return levels

def cheb(lv, x, r):
    # Chebyshev smoothing on D^-1 A over [rho/30, 1.1 rho]; x updated for A x = r
    lo, hi = lv.rho / 30.0, 1.1 * lv.rho
    th = 0.5 * (hi + lo); de = 0.5 * (hi - lo)
    sig = th / de; rh = 1.0 / sig
    res = lv.Dinv * (r - lv.A @ x)
    dd = res / th
    x = x + dd
    for _ in range(lv.deg - 1):
        res = res - lv.Dinv * (lv.A @ dd)
        rh2 = 1.0 / (2 * sig - rh)
        dd = rh2 * rh * dd + 2 * rh2 / de * res
        rh = rh2
        x = x + dd
    return x

def vcycle(levels, r, l=0):
    lv = levels[l]
    if l == len(levels) - 1:
        return lv.Cinv @ r
    x = cheb(lv, np.zeros_like(r), r)
    rc = lv.R @ (r - lv.A @ x)
    x = x + lv.P @ vcycle(levels, rc, l + 1)
    x = cheb(lv, x, r)
    return x
