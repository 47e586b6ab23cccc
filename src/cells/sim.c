/* sim: one clone run (include/folia/sim.h).
 *
 * Checkpoint format (version 3, native byte order, refused on a foreign one):
 *   header  "FOLIASIM" | u32 version | u32 0x01020304 | u64 parameter hash | u64 payload bytes
 *   payload indices, kappa, step, initial count, 4 rng states, clone arrays, history
 *   trailer u64 FNV-1a checksum of header + payload
 * The parameter hash (fol_params_trajectory_hash) covers the parameters that the scene
 * table marks as shaping the trajectory, not the stopping rules, clones per kappa or
 * output settings, so a checkpointed run can be continued with a larger cap. */
#include "folia/sim.h"
#include "core/hash.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "folia/fit.h"
#include "cells/growth.h"
#include "cells/relax.h"
#include "core/linalg.h"
#include "folia/rng.h"
#include "folia/scene.h"

#include "core/bytes.h"
#include "cells/step_record.h"

#define SIM_MAGIC "FOLIASIM"
#define SIM_VERSION 5u /* 3: the parameter hash from the scene table; 4: refreshes, changed;
                          * 5: settle_iterations */
#define SIM_ENDIAN 0x01020304u
#define HEADER_BYTES (8 + 4 + 4 + 8 + 8)

struct fol_sim {
    fol_params p;
    int kappa_index, clone_index;
    double kappa;
    fol_clone c;
    fol_relaxer *rx;
    fol_growth_streams st;
    int step;              /* steps done */
    size_t n_initial;      /* cells of the initial clone */
    fol_step_record *hist;
    size_t hist_len, hist_cap;
};

/* ---- records ---- */

static void init_record(fol_step_record *r, int step, size_t cells)
{
    memset(r, 0, sizeof *r);
    r->step = step;
    r->cells = cells;
    for (int i = 0; i < 9; i++)
        r->F[i] = NAN;
    r->detF = NAN;
    r->fit_cond = NAN;
}

static int push_record(fol_sim *s, const fol_step_record *r, fol_error *err)
{
    if (s->hist_len == s->hist_cap) {
        size_t cap = s->hist_cap ? 2 * s->hist_cap : 64;
        fol_step_record *h = realloc(s->hist, cap * sizeof *h);
        if (!h)
            return fol_error_set(err, FOL_ENOMEM, "out of memory for %zu history records", cap);
        s->hist = h;
        s->hist_cap = cap;
    }
    s->hist[s->hist_len++] = *r;
    return FOL_OK;
}

/* F of eqn 8 after step `step`, when the fit stage is on and this is a fit step. */
static int maybe_fit(fol_sim *s, fol_step_record *r, fol_error *err)
{
    if (!(s->p.stages & FOL_STAGE_FIT) || s->p.fit.every <= 0 || r->step % s->p.fit.every != 0)
        return FOL_OK;
    double F[9], cond;
    int rc = fol_fit_clone(&s->c, F, &cond, err);
    if (rc)
        return fol_error_prefix(err, "fit after step %d: ", r->step);
    memcpy(r->F, F, sizeof F);
    r->detF = fol_det3(F);
    r->fit_cond = cond;
    return FOL_OK;
}

static int check_params(const fol_params *p, int kappa_index, int clone_index, fol_error *err)
{
    int rc = fol_growth_check(&p->cells, p->mech.r0, err);
    if (rc)
        return rc;
    if (kappa_index < 0 || kappa_index >= p->cells.n_kappa)
        return fol_error_set(err, FOL_EINPUT, "kappa index %d outside [0, %d)", kappa_index, p->cells.n_kappa);
    if (clone_index < 0)
        return fol_error_set(err, FOL_EINPUT, "clone index %d must be >= 0", clone_index);
    if ((p->stages & FOL_STAGE_FIT) && p->fit.every < 1)
        return fol_error_set(err, FOL_EINPUT, "fit.every must be >= 1, got %d", p->fit.every);
    return FOL_OK;
}

static int sim_alloc(fol_sim **out, const fol_params *p, int kappa_index, int clone_index,
                     fol_error *err)
{
    fol_sim *s = calloc(1, sizeof *s);
    if (!s)
        return fol_error_set(err, FOL_ENOMEM, "out of memory for a simulation");
    s->p = *p;
    s->kappa_index = kappa_index;
    s->clone_index = clone_index;
    s->kappa = p->cells.kappa[kappa_index];
    int rc = fol_clone_init(&s->c, 0, err);
    if (!rc)
        rc = fol_relaxer_create(&s->rx, err);
    if (rc) {
        fol_sim_destroy(s);
        return rc;
    }
    *out = s;
    return FOL_OK;
}

int fol_sim_create(fol_sim **out, const fol_params *p, int kappa_index, int clone_index,
                   fol_error *err)
{
    *out = NULL;
    int rc = check_params(p, kappa_index, clone_index, err);
    if (rc)
        return rc;
    fol_sim *s;
    rc = sim_alloc(&s, p, kappa_index, clone_index, err);
    if (rc)
        return rc;
    rc = fol_growth_streams_init(&s->st, p->seed, kappa_index, clone_index, err);
    if (!rc)
        rc = fol_growth_initial_clone(&s->c, &p->cells, p->mech.r0, &s->st, err);
    fol_step_record r0;
    init_record(&r0, 0, s->c.n);
    if (!rc) {
        rc = fol_relax(s->rx, &s->c, &p->mech, &p->relax, &r0.relax_growth, err);
        if (rc)
            fol_error_prefix(err, "initial relaxation: ");
    }
    /* Markers refer to the relaxed initial clone. */
    if (!rc)
        rc = fol_clone_set_marker_reference(&s->c, err);
    if (!rc) {
        r0.relax_division.residual = r0.relax_growth.residual;
        r0.relax_division.unbonded = r0.relax_growth.unbonded;
        r0.relax_division.unbonded_markers = r0.relax_growth.unbonded_markers;
        s->n_initial = s->c.n;
        rc = maybe_fit(s, &r0, err);
    }
    if (!rc)
        rc = push_record(s, &r0, err);
    if (rc) {
        fol_sim_destroy(s);
        return rc;
    }
    *out = s;
    return FOL_OK;
}

void fol_sim_destroy(fol_sim *s)
{
    if (!s)
        return;
    fol_clone_free(&s->c);
    fol_relaxer_destroy(s->rx);
    free(s->hist);
    free(s);
}

int fol_sim_step(fol_sim *s, fol_step_record *rec, fol_error *err)
{
    int step = s->step + 1;
    size_t before = s->c.n;
    fol_step_record r;
    init_record(&r, step, before);
    /* Growth substep (eqn 3), then relaxation: to relax.growth_tol when a division follows,
     * whose relaxation to relax.tol settles the step anyway (doc/performance.md). */
    fol_growth_grow(&s->c);
    fol_relax_params growth_relax = s->p.relax;
    if (growth_relax.growth_tol > growth_relax.tol && fol_growth_due(&s->c) > 0)
        growth_relax.tol = growth_relax.growth_tol;
    int rc = fol_relax(s->rx, &s->c, &s->p.mech, &growth_relax, &r.relax_growth, err);
    if (rc)
        return fol_error_prefix(err, "step %d, relaxation after growth: ", step);
    /* Division substep (eqn 5), then relaxation unless nothing divided. */
    rc = fol_growth_divide(&s->c, &s->p.cells, s->kappa, step, &s->st, &r.divisions, err);
    if (rc)
        return fol_error_prefix(err, "step %d, division: ", step);
    if (r.divisions > 0) {
        rc = fol_relax(s->rx, &s->c, &s->p.mech, &s->p.relax, &r.relax_division, err);
        if (rc)
            return fol_error_prefix(err, "step %d, relaxation after division: ", step);
    } else { /* the same state, 0 iterations */
        r.relax_division.residual = r.relax_growth.residual;
        r.relax_division.unbonded = r.relax_growth.unbonded;
        r.relax_division.unbonded_markers = r.relax_growth.unbonded_markers;
    }
    r.cells = s->c.n;
    r.dcn = fol_dcn(before, s->c.n); /* eqn 4 */
    rc = maybe_fit(s, &r, err);
    if (rc)
        return rc;
    rc = push_record(s, &r, err);
    if (rc)
        return rc;
    s->step = step;
    if (rec)
        *rec = r;
    return FOL_OK;
}

int fol_sim_finished(const fol_sim *s)
{
    const fol_cells_params *c = &s->p.cells;
    if (s->step >= c->max_steps)
        return 1;
    if (c->stop_cells > 0 && s->c.n >= (size_t)c->stop_cells)
        return 1;
    if (c->stop_factor > 0.0 && (double)s->c.n >= c->stop_factor * (double)s->n_initial)
        return 1;
    return 0;
}

const fol_clone *fol_sim_clone(const fol_sim *s) { return &s->c; }
int fol_sim_kappa_index(const fol_sim *s) { return s->kappa_index; }

double fol_sim_kappa(const fol_sim *s) { return s->kappa; }
size_t fol_sim_history_len(const fol_sim *s) { return s->hist_len; }
const fol_step_record *fol_sim_history(const fol_sim *s) { return s->hist; }

/* ---- checkpoint ---- */

int fol_sim_serialize(const fol_sim *s, void **buf, size_t *len, fol_error *err)
{
    *buf = NULL;
    *len = 0;
    fol_wbuf b = {0};
    fol_wbuf_put(&b, SIM_MAGIC, 8);
    FOL_PUT(&b, (uint32_t)SIM_VERSION);
    FOL_PUT(&b, (uint32_t)SIM_ENDIAN);
    FOL_PUT(&b, fol_params_trajectory_hash(&s->p));
    FOL_PUT(&b, (uint64_t)0); /* payload bytes, patched below */
    size_t start = b.len;
    FOL_PUT(&b, (int32_t)s->kappa_index);
    FOL_PUT(&b, (int32_t)s->clone_index);
    FOL_PUT(&b, s->kappa);
    FOL_PUT(&b, (int32_t)s->step);
    FOL_PUT(&b, (uint64_t)s->n_initial);
    const fol_rng *rs[4] = {&s->st.sizes, &s->st.rates, &s->st.directions, &s->st.markers};
    for (int i = 0; i < 4; i++) {
        uint64_t w[FOL_RNG_STATE_WORDS];
        fol_rng_save(rs[i], w);
        fol_wbuf_put(&b, w, sizeof w);
    }
    const fol_clone *c = &s->c;
    size_t n = c->n;
    FOL_PUT(&b, (uint64_t)n);
    FOL_PUT(&b, (int64_t)c->next_id);
    FOL_PUT(&b, (uint64_t)c->n_markers);
    fol_wbuf_put(&b, c->pos, 3 * n * sizeof(double));
    fol_wbuf_put(&b, c->g, n * sizeof(double));
    fol_wbuf_put(&b, c->rate, n * sizeof(double));
    fol_wbuf_put(&b, c->radius, n * sizeof(double));
    fol_wbuf_put(&b, c->label, n * sizeof(int32_t));
    fol_wbuf_put(&b, c->marker, n * sizeof(int32_t));
    fol_wbuf_put(&b, c->id, n * sizeof(int64_t));
    fol_wbuf_put(&b, c->parent, n * sizeof(int64_t));
    fol_wbuf_put(&b, c->birth, n * sizeof(int32_t));
    fol_wbuf_put(&b, c->marker_ref, 3 * c->n_markers * sizeof(double));
    FOL_PUT(&b, (uint64_t)s->hist_len);
    for (size_t k = 0; k < s->hist_len; k++) {
        fol_step_record_put(&b, &s->hist[k]);
    }
    if (b.oom) {
        free(b.p);
        return fol_error_set(err, FOL_ENOMEM, "out of memory serialising a clone of %zu cells", n);
    }
    uint64_t payload = b.len - start;
    memcpy(b.p + HEADER_BYTES - 8, &payload, 8);
    uint64_t sum = fol_fnv1a(FOL_FNV_INIT, b.p, b.len);
    FOL_PUT(&b, sum);
    if (b.oom) {
        free(b.p);
        return fol_error_set(err, FOL_ENOMEM, "out of memory serialising a clone of %zu cells", n);
    }
    *buf = b.p;
    *len = b.len;
    return FOL_OK;
}

#define CK "checkpoint refused: "

/* Parse the payload into s (allocated, streams and clone empty). */
static int parse_payload(fol_sim *s, fol_rbuf *b, fol_error *err)
{
    int ki = fol_rbuf_i32(b), ci = fol_rbuf_i32(b);
    double kappa = fol_rbuf_f64(b);
    int step = fol_rbuf_i32(b);
    uint64_t n_initial = fol_rbuf_u64(b);
    if (b->bad)
        return fol_error_set(err, FOL_EINPUT, CK "payload truncated in the run indices");
    if (ki != s->kappa_index || ci != s->clone_index)
        return fol_error_set(err, FOL_EINPUT, CK "internal indices (%d, %d) differ from the header", ki, ci);
    if (memcmp(&kappa, &s->kappa, sizeof kappa) != 0)
        return fol_error_set(err, FOL_EINPUT, CK "kappa %g differs from the parameters' %g", kappa, s->kappa);
    if (step < 0)
        return fol_error_set(err, FOL_EINPUT, CK "negative step count %d", step);
    s->step = step;
    s->n_initial = (size_t)n_initial;
    fol_rng *rs[4] = {&s->st.sizes, &s->st.rates, &s->st.directions, &s->st.markers};
    for (int i = 0; i < 4; i++) {
        uint64_t w[FOL_RNG_STATE_WORDS];
        fol_rbuf_get(b, w, sizeof w);
        if (b->bad)
            return fol_error_set(err, FOL_EINPUT, CK "payload truncated in the random streams");
        int rc = fol_rng_load(rs[i], w, err);
        if (rc)
            return fol_error_prefix(err, CK "stream %d: ", i);
    }
    uint64_t n = fol_rbuf_u64(b);
    int64_t next_id = fol_rbuf_i64(b);
    uint64_t nm = fol_rbuf_u64(b);
    size_t per_cell = 6 * sizeof(double) + 3 * sizeof(int32_t) + 2 * sizeof(int64_t);
    if (b->bad || n > (b->len - b->pos) / per_cell || nm > n || n_initial == 0 || n == 0)
        return fol_error_set(err, FOL_EINPUT, CK "inconsistent clone size (%llu cells, %llu markers)",
                             (unsigned long long)n, (unsigned long long)nm);
    fol_clone *c = &s->c;
    int rc = fol_clone_reserve(c, (size_t)n, err);
    if (rc)
        return rc;
    c->n = (size_t)n;
    c->next_id = next_id;
    fol_rbuf_get(b, c->pos, 3 * n * sizeof(double));
    fol_rbuf_get(b, c->g, n * sizeof(double));
    fol_rbuf_get(b, c->rate, n * sizeof(double));
    fol_rbuf_get(b, c->radius, n * sizeof(double));
    fol_rbuf_get(b, c->label, n * sizeof(int32_t));
    fol_rbuf_get(b, c->marker, n * sizeof(int32_t));
    fol_rbuf_get(b, c->id, n * sizeof(int64_t));
    fol_rbuf_get(b, c->parent, n * sizeof(int64_t));
    fol_rbuf_get(b, c->birth, n * sizeof(int32_t));
    if (b->bad)
        return fol_error_set(err, FOL_EINPUT, CK "payload truncated in the cell arrays");
    c->marker_ref = malloc(3 * (nm ? nm : 1) * sizeof(double));
    if (!c->marker_ref)
        return fol_error_set(err, FOL_ENOMEM, "out of memory for %llu markers", (unsigned long long)nm);
    c->n_markers = (size_t)nm;
    fol_rbuf_get(b, c->marker_ref, 3 * nm * sizeof(double));
    for (size_t i = 0; i < c->n; i++)
        if (c->marker[i] < -1 || c->marker[i] >= (int64_t)nm || c->id[i] < 0 || c->id[i] >= next_id)
            return fol_error_set(err, FOL_EINPUT, CK "cell %zu has marker %d or id %lld out of range",
                                 i, c->marker[i], (long long)c->id[i]);
    uint64_t hl = fol_rbuf_u64(b);
    if (b->bad || hl == 0 || hl > (b->len - b->pos) / FOL_STEP_RECORD_BYTES)
        return fol_error_set(err, FOL_EINPUT, CK "inconsistent history length %llu", (unsigned long long)hl);
    s->hist = malloc((size_t)hl * sizeof *s->hist);
    if (!s->hist)
        return fol_error_set(err, FOL_ENOMEM, "out of memory for %llu history records", (unsigned long long)hl);
    s->hist_cap = (size_t)hl;
    for (size_t k = 0; k < hl; k++) {
        fol_step_record_get(b, &s->hist[k]);
    }
    s->hist_len = (size_t)hl;
    if (b->bad)
        return fol_error_set(err, FOL_EINPUT, CK "payload truncated in the history");
    if (s->hist[hl - 1].step != step || s->hist[hl - 1].cells != c->n)
        return fol_error_set(err, FOL_EINPUT, CK "history ends at step %d with %zu cells, state is step %d with %zu",
                             s->hist[hl - 1].step, s->hist[hl - 1].cells, step, c->n);
    if (b->pos != b->len)
        return fol_error_set(err, FOL_EINPUT, CK "%zu unexpected bytes after the history", b->len - b->pos);
    return FOL_OK;
}

int fol_sim_deserialize(fol_sim **out, const fol_params *p, const void *buf, size_t len,
                        fol_error *err)
{
    *out = NULL;
    const unsigned char *q = buf;
    if (len < HEADER_BYTES + 8)
        return fol_error_set(err, FOL_EINPUT, CK "%zu bytes is too short for a folia checkpoint", len);
    if (memcmp(q, SIM_MAGIC, 8) != 0)
        return fol_error_set(err, FOL_EINPUT, CK "not a folia simulation checkpoint (bad magic)");
    uint32_t version, endian;
    uint64_t hash, payload;
    memcpy(&version, q + 8, 4);
    memcpy(&endian, q + 12, 4);
    memcpy(&hash, q + 16, 8);
    memcpy(&payload, q + 24, 8);
    if (endian != SIM_ENDIAN)
        return fol_error_set(err, FOL_EINPUT, CK "written on a machine of other byte order");
    if (version != SIM_VERSION)
        return fol_error_set(err, FOL_EINPUT, CK "format version %u, this build reads version %u",
                             version, SIM_VERSION);
    if (payload != len - HEADER_BYTES - 8)
        return fol_error_set(err, FOL_EINPUT, CK "truncated or padded: %zu bytes, header says %llu",
                             len, (unsigned long long)(payload + HEADER_BYTES + 8));
    uint64_t sum;
    memcpy(&sum, q + len - 8, 8);
    if (fol_fnv1a(FOL_FNV_INIT, q, len - 8) != sum)
        return fol_error_set(err, FOL_EINPUT, CK "checksum mismatch: the data are corrupted");
    uint64_t want = fol_params_trajectory_hash(p);
    if (hash != want)
        return fol_error_set(err, FOL_EINPUT,
                             CK "written with other parameters (hash %016llx, these parameters %016llx)",
                             (unsigned long long)hash, (unsigned long long)want);
    /* indices come first in the payload */
    int32_t ki, ci;
    memcpy(&ki, q + HEADER_BYTES, 4);
    memcpy(&ci, q + HEADER_BYTES + 4, 4);
    int rc = check_params(p, ki, ci, err);
    if (rc)
        return fol_error_prefix(err, CK);
    fol_sim *s;
    rc = sim_alloc(&s, p, ki, ci, err);
    if (rc)
        return rc;
    fol_rbuf b = {q + HEADER_BYTES, (size_t)payload, 0, 0};
    rc = parse_payload(s, &b, err);
    if (rc) {
        fol_sim_destroy(s);
        return rc;
    }
    *out = s;
    return FOL_OK;
}
