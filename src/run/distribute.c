/* distribute: the cells stage over MPI ranks (src/run/distribute.h). */
#include "run/distribute.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "folia_config.h"
#include "core/progress.h"

/* ---- the plan (pure) ------------------------------------------------------------------------ */

typedef struct {
    double cost;
    size_t i;
} costed;

static int by_cost(const void *a, const void *b)
{
    const costed *x = a, *y = b;
    if (x->cost != y->cost)
        return x->cost < y->cost ? 1 : -1; /* largest first */
    return (x->i > y->i) - (x->i < y->i);
}

void fol_dist_assign(size_t n, const double *cost, int ranks, int *owner)
{
    costed *c = malloc((n + 1) * sizeof *c);
    double *load = calloc((size_t)ranks, sizeof *load);
    if (!c || !load) { /* no memory for the balance: a round robin is still a plan */
        for (size_t i = 0; i < n; i++)
            owner[i] = (int)(i % (size_t)ranks);
        free(c);
        free(load);
        return;
    }
    for (size_t i = 0; i < n; i++)
        c[i] = (costed){cost[i], i};
    if (n > 1)
        qsort(c, n, sizeof *c, by_cost);
    for (size_t k = 0; k < n; k++) {
        int best = 0;
        for (int r = 1; r < ranks; r++)
            if (load[r] < load[best])
                best = r;
        owner[c[k].i] = best;
        load[best] += c[k].cost;
    }
    free(c);
    free(load);
}

#if FOL_HAVE_MPI

#include <limits.h>
#include <mpi.h>
#include <signal.h>
#include <time.h>

#include "core/progress.h"

#include "run/checkpoint.h"
#include "run/cells_common.h"
#include "cells/step_record.h"

#define TAG_UP 22001   /* worker -> rank 0: a finished clone, or the end of its part */
#define TAG_DOWN 22002 /* rank 0 -> worker: STOP, or the run's FINAL status */
enum { MSG_CLONE = 1, MSG_END, MSG_STOP, MSG_FINAL };

typedef struct outgoing {
    MPI_Request req;
    fol_wbuf b;
} outgoing;

typedef struct dist {
    run_ctx *x;
    int rank, size, ki;           /* ki: the kappa being run */
    int *owner;                   /* rank of clone (ki, ci) at ki * clones + ci; -1: finished */
    uint8_t *mine;                /* this rank's clones of kappa ki */
    volatile sig_atomic_t stop;   /* a signal, rank 0's STOP, a failure: stop at the next step */
    int rc;                       /* first failure of this rank's hooks or messages */
    fol_error err;
    int clones_run;
    /* a worker's finished clones: packed by any thread, handed to MPI by thread 0 */
    fol_wbuf *queue;
    size_t nqueue, capqueue;
    outgoing *out;
    size_t nout, capout;
    /* rank 0 */
    uint8_t *ended;               /* per rank: its part has ended */
    int n_ended, stop_sent, peer_rc, peer_rank;
    fol_error peer_err;
    fol_progress pr;
    int done, total;
    /* wall seconds in MPI calls during the run, and (rank 0) waiting for the others' last
     * clones at the end; the workers' largest share comes with their END */
    double comm, wait, peer_comm;
} dist;

static void fail(dist *d, int rc, const char *msg)
{
    if (!d->rc) {
        d->rc = rc;
        fol_error_set(&d->err, rc, "%s", msg);
    }
    d->stop = 1;
}

static void nap(void) { nanosleep(&(struct timespec){0, 1000000}, NULL); }

/* A message received whole, or NULL (no memory: the message is lost, the run fails). */
static unsigned char *recv_bytes(const MPI_Status *st, int tag, int *count)
{
    MPI_Get_count(st, MPI_BYTE, count);
    unsigned char *b = malloc((size_t)*count + 1);
    MPI_Recv(b ? b : (unsigned char[1]){0}, b ? *count : 0, MPI_BYTE, st->MPI_SOURCE, tag, MPI_COMM_WORLD,
             MPI_STATUS_IGNORE);
    return b;
}

static void put_text(fol_wbuf *b, int rc, const char *msg)
{
    FOL_PUT(b, (int32_t)rc);
    fol_wbuf_put(b, msg, strlen(msg) + 1);
}

/* ---- a worker: its finished clones to rank 0 ------------------------------------------------ */

/* fol_ensemble_hooks.on_clone_done of a worker: the clone packed for rank 0. */
static void worker_clone_done(void *ctx, int ci, const fol_sim *s)
{
    dist *d = ctx;
    const fol_step_record *h = fol_sim_history(s);
    size_t n = fol_sim_history_len(s);
    fol_wbuf b = {0};
    FOL_PUT(&b, (int32_t)MSG_CLONE);
    FOL_PUT(&b, (int32_t)d->ki);
    FOL_PUT(&b, (int32_t)ci);
    FOL_PUT(&b, (uint64_t)n);
    for (size_t i = 0; i < n; i++)
        fol_step_record_put(&b, &h[i]);
    fol_frame_list L = {0};
    fol_error e;
    int frame = d->x->p->out.final_frame;
    FOL_PUT(&b, (int32_t)frame);
    if (frame && fol_frames_add(&L, d->ki, ci, (int)n - 1, fol_sim_clone(s), &e) == FOL_OK)
        fol_frame_put(&b, &L.v[0]);
    else if (frame)
        b.oom = 1;
    fol_frames_free(&L);
    if (!b.oom && b.len > INT_MAX)
        fail(d, FOL_ENOMEM, "a finished clone is over 2 GB as a message");
    if (d->nqueue == d->capqueue) {
        size_t cap = d->capqueue ? 2 * d->capqueue : 16;
        fol_wbuf *q = realloc(d->queue, cap * sizeof *q);
        if (q)
            d->queue = q, d->capqueue = cap;
    }
    if (b.oom || d->nqueue == d->capqueue) {
        free(b.p);
        fail(d, FOL_ENOMEM, "out of memory packing a finished clone for rank 0");
        return;
    }
    d->queue[d->nqueue++] = b;
    d->clones_run++;
}

/* The queued clones handed to MPI (non-blocking: rank 0 takes them when it polls), the
 * finished sends released, and a STOP from rank 0 seen. */
static void worker_poll(void *ctx)
{
    dist *d = ctx;
    double t0 = fol_wall_seconds();
    if (d->x->o->stop && *d->x->o->stop)
        d->stop = 1;
    for (size_t k = 0; k < d->nqueue; k++) {
        if (d->nout == d->capout) {
            size_t cap = d->capout ? 2 * d->capout : 16;
            outgoing *o = realloc(d->out, cap * sizeof *o);
            if (!o) {
                fail(d, FOL_ENOMEM, "out of memory sending a finished clone");
                return;
            }
            d->out = o, d->capout = cap;
        }
        outgoing *o = &d->out[d->nout++];
        o->b = d->queue[k];
        MPI_Isend(o->b.p, (int)o->b.len, MPI_BYTE, 0, TAG_UP, MPI_COMM_WORLD, &o->req);
    }
    d->nqueue = 0;
    for (size_t k = 0; k < d->nout;) {
        int done = 0;
        MPI_Test(&d->out[k].req, &done, MPI_STATUS_IGNORE);
        if (done) {
            free(d->out[k].b.p);
            d->out[k] = d->out[--d->nout];
        } else {
            k++;
        }
    }
    int flag = 0;
    MPI_Status st;
    MPI_Iprobe(0, TAG_DOWN, MPI_COMM_WORLD, &flag, &st);
    if (flag) { /* before its part has ended a worker only gets STOP */
        int count;
        free(recv_bytes(&st, TAG_DOWN, &count));
        d->stop = 1;
    }
    d->comm += fol_wall_seconds() - t0;
}

/* The end of a worker's part: every clone sent, its status to rank 0, the run's status
 * back (STOPs crossing the status on the way are dropped). */
static int worker_end(dist *d, int rc, fol_error *err)
{
    if (!rc && d->rc)
        rc = fol_error_set(err, d->rc, "%s", d->err.msg);
    while (d->nout || d->nqueue) {
        worker_poll(d);
        if (d->nout)
            nap();
    }
    fol_wbuf b = {0};
    FOL_PUT(&b, (int32_t)MSG_END);
    FOL_PUT(&b, (int32_t)d->clones_run);
    FOL_PUT(&b, d->comm);
    put_text(&b, rc, rc ? err->msg : "");
    MPI_Send(b.p, b.oom ? 0 : (int)b.len, MPI_BYTE, 0, TAG_UP, MPI_COMM_WORLD);
    free(b.p);
    for (;;) {
        int flag = 0, count;
        MPI_Status st;
        MPI_Iprobe(0, TAG_DOWN, MPI_COMM_WORLD, &flag, &st);
        if (!flag) {
            nap(); /* not MPI_Recv: OpenMPI spins in it, taking a core from ranks that compute */
            continue;
        }
        unsigned char *m = recv_bytes(&st, TAG_DOWN, &count);
        fol_rbuf r = {m, m ? (size_t)count : 0, 0, 0};
        if (fol_rbuf_i32(&r) != MSG_FINAL) {
            free(m);
            continue;
        }
        int final = fol_rbuf_i32(&r);
        const char *msg = !r.bad && r.pos < r.len && !m[count - 1] ? (const char *)m + r.pos : "(no message)";
        int out = r.bad ? fol_error_set(err, FOL_EIO, "rank 0's status is truncated")
                        : final ? fol_error_set(err, final, "%s", msg) : FOL_OK;
        free(m);
        return out;
    }
}

/* ---- rank 0: every rank's clones kept as its own ---------------------------------------------- */

/* Clone (ki, ci) of history h (taken over) kept on rank 0, with what one process does when
 * a clone finishes: its warnings, progress, and a checkpoint when one is due. */
static void root_keep(dist *d, int ki, int ci, fol_step_record *h, size_t n)
{
    run_ctx *x = d->x;
    x->kr[ki].hist[ci] = h;
    x->kr[ki].len[ci] = n;
    x->sum->warnings += fol_stage_count_capped(x, &d->pr, ki, ci, h, n);
    fol_progress_detail(&d->pr, "%d of %d clones on %d ranks", ++d->done, d->total, d->size);
    fol_progress_update(&d->pr, d->done);
    fol_error e;
    if (fol_ckpt_due(x) && fol_ckpt_write(x, NULL, ki, &e))
        fail(d, e.code, e.msg);
}

/* fol_ensemble_hooks.on_clone_done of rank 0: one of its own clones. */
static void root_clone_done(void *ctx, int ci, const fol_sim *s)
{
    dist *d = ctx;
    fol_step_record *h = NULL;
    size_t n = fol_sim_history_len(s);
    fol_error e;
    int rc = fol_step_records_dup(fol_sim_history(s), n, &h, &e);
    if (!rc && d->x->p->out.final_frame)
        rc = fol_frames_add(&d->x->frames, d->ki, ci, (int)n - 1, fol_sim_clone(s), &e);
    if (rc) {
        free(h);
        fail(d, rc, e.msg);
        return;
    }
    d->clones_run++;
    root_keep(d, d->ki, ci, h, n);
}

/* A worker's finished clone, checked against the plan before it is kept. */
static void root_take_clone(dist *d, int src, fol_rbuf *r)
{
    const fol_params *p = d->x->p;
    int ki = fol_rbuf_i32(r), ci = fol_rbuf_i32(r);
    uint64_t n = fol_rbuf_u64(r);
    char why[256];
    if (r->bad || ki < 0 || ki >= p->cells.n_kappa || ci < 0 || ci >= p->cells.clones ||
        d->owner[(size_t)ki * p->cells.clones + ci] != src || d->x->kr[ki].hist[ci] || n < 1 ||
        n > (r->len - r->pos) / FOL_STEP_RECORD_BYTES) {
        snprintf(why, sizeof why, "rank %d sent a clone outside its part (kappa index %d, clone %d)", src, ki, ci);
        fail(d, FOL_EIO, why);
        return;
    }
    fol_step_record *h = malloc((size_t)n * sizeof *h);
    if (!h) {
        fail(d, FOL_ENOMEM, "out of memory for another rank's clone");
        return;
    }
    for (uint64_t i = 0; i < n; i++)
        fol_step_record_get(r, &h[i]);
    fol_error e;
    if (fol_rbuf_i32(r) && fol_frame_get(&d->x->frames, r, &e)) {
        free(h);
        fail(d, e.code, e.msg);
        return;
    }
    root_keep(d, ki, ci, h, (size_t)n);
}

static void root_take_end(dist *d, int src, fol_rbuf *r)
{
    d->clones_run += fol_rbuf_i32(r);
    double comm = fol_rbuf_f64(r);
    d->peer_comm = fmax(d->peer_comm, comm);
    int rc = fol_rbuf_i32(r);
    if (r->bad)
        rc = FOL_EIO;
    d->ended[src] = 1;
    d->n_ended++;
    if (rc && (!d->peer_rc || d->peer_rc == FOL_EINTERRUPT)) { /* a failure says more than a stop */
        d->peer_rc = rc;
        d->peer_rank = src;
        fol_error_set(&d->peer_err, rc, "%s", r->pos < r->len && !r->p[r->len - 1] ? (const char *)r->p + r->pos : "");
    }
    if (rc)
        d->stop = 1; /* the others stop too: the run cannot finish */
}

/* fol_ensemble_hooks.poll of rank 0: every message waiting, and STOP to the workers once
 * the run is to stop. */
static void root_poll(void *ctx)
{
    dist *d = ctx;
    if (d->x->o->stop && *d->x->o->stop)
        d->stop = 1;
    for (;;) {
        int flag = 0, count;
        MPI_Status st;
        double t0 = fol_wall_seconds();
        MPI_Iprobe(MPI_ANY_SOURCE, TAG_UP, MPI_COMM_WORLD, &flag, &st);
        unsigned char *m = flag ? recv_bytes(&st, TAG_UP, &count) : NULL;
        d->comm += fol_wall_seconds() - t0;
        if (!flag)
            break;
        if (!m) {
            fail(d, FOL_ENOMEM, "out of memory receiving from another rank");
            continue;
        }
        fol_rbuf r = {m, (size_t)count, 0, 0};
        int type = fol_rbuf_i32(&r);
        if (type == MSG_CLONE)
            root_take_clone(d, st.MPI_SOURCE, &r);
        else if (type == MSG_END)
            root_take_end(d, st.MPI_SOURCE, &r);
        free(m);
    }
    for (int w = 1; d->stop && !d->stop_sent && w < d->size; w++) {
        int32_t stop = MSG_STOP;
        if (!d->ended[w])
            MPI_Send(&stop, sizeof stop, MPI_BYTE, w, TAG_DOWN, MPI_COMM_WORLD);
    }
    if (d->stop)
        d->stop_sent = 1;
}

/* The run's status from rank 0's own and its workers': a failure before an interruption. */
static int root_status(dist *d, int rc, fol_error *err)
{
    if (!rc && d->rc)
        rc = fol_error_set(err, d->rc, "%s", d->err.msg);
    if ((!rc || rc == FOL_EINTERRUPT) && d->peer_rc && d->peer_rc != FOL_EINTERRUPT)
        return fol_error_set(err, d->peer_rc, "rank %d of %d: %s", d->peer_rank, d->size, d->peer_err.msg);
    if (!rc && (d->peer_rc || d->stop))
        rc = FOL_EINTERRUPT;
    return rc;
}

/* The end on rank 0: every worker's part ended, the checkpoint of an unfinished run
 * written, the status sent to every worker. */
static int root_end(dist *d, int rc, fol_error *err)
{
    run_ctx *x = d->x;
    if (rc)
        d->stop = 1;
    double t0 = fol_wall_seconds();
    while (d->n_ended < d->size - 1) {
        root_poll(d);
        if (d->n_ended < d->size - 1)
            nap();
    }
    d->wait = fol_wall_seconds() - t0;
    rc = root_status(d, rc, err);
    int total = 0, done = 0;
    for (int ki = 0; ki < x->p->cells.n_kappa; ki++)
        for (int ci = 0; ci < x->kr[ki].n_clones; ci++, total++)
            done += x->kr[ki].hist[ci] != NULL;
    if (rc) { /* the clones finished on every rank are kept for --resume */
        fol_error ce;
        int crc = fol_ckpt_write(x, NULL, -1, &ce);
        if (rc == FOL_EINTERRUPT)
            rc = crc ? fol_error_set(err, crc, "interrupted (%d of %d clones finished on %d ranks); %s", done, total,
                                     d->size, ce.msg)
                     : fol_error_set(err, rc, "interrupted (%d of %d clones finished on %d ranks); checkpoint written to "
                                     "%s (continue with --resume)", done, total, d->size, x->ckpt_path);
        else if (!crc && done)
            fol_error_prefix(err, "the %d clones finished are kept in %s (--resume runs the rest); ", done,
                             x->ckpt_path);
    } else if (done != total) {
        rc = fol_error_set(err, FOL_EIO, "%d of %d clones came back from the ranks", done, total);
    }
    fol_wbuf b = {0};
    FOL_PUT(&b, (int32_t)MSG_FINAL);
    put_text(&b, rc, rc ? err->msg : "");
    for (int w = 1; w < d->size; w++)
        MPI_Send(b.p, b.oom ? 0 : (int)b.len, MPI_BYTE, w, TAG_DOWN, MPI_COMM_WORLD);
    free(b.p);
    x->sum->clones_run += d->clones_run;
    fol_frames_sort(&x->frames);
    if (!rc)
        fol_progress_finish(&d->pr, d->done);
    fol_progress_break(&d->pr); /* the message after it on a line of its own */
    double el = fol_wall_seconds() - d->pr.start;
    if (!rc && x->o->progress) /* what the ranks cost (bench/bench_mpi.sh reads this line) */
        fprintf(x->o->progress, "ranks: %d; rank 0: %.3g s in MPI calls (%.2f %% of %.3g s), %.3g s waiting for the "
                "others' last clones; the others: at most %.3g s in MPI calls\n", d->size, d->comm,
                100 * d->comm / fmax(el, 1e-9), el, d->wait, d->peer_comm);
    return rc;
}

/* ---- the stage -------------------------------------------------------------------------------- */

/* d->owner: the plan, the same on every rank (it depends on the checkpoint only). */
static int plan(dist *d, fol_error *err)
{
    const fol_params *p = d->x->p;
    size_t n = (size_t)p->cells.n_kappa * p->cells.clones, m = 0;
    d->owner = malloc((n + 1) * sizeof *d->owner);
    int *sub = malloc((n + 1) * sizeof *sub);
    double *cost = calloc(n + 1, sizeof *cost);
    size_t *at = malloc((n + 1) * sizeof *at);
    d->mine = malloc((size_t)p->cells.clones);
    d->ended = calloc((size_t)d->size, 1);
    if (!d->owner || !sub || !cost || !at || !d->mine || !d->ended) {
        free(sub), free(cost), free(at);
        return fol_error_set(err, FOL_ENOMEM, "out of memory planning %zu clones over %d ranks", n, d->size);
    }
    for (size_t i = 0; i < n; i++) {
        int ki = (int)(i / (size_t)p->cells.clones), ci = (int)(i % (size_t)p->cells.clones);
        d->owner[i] = -1;
        if (!d->x->kr[ki].hist[ci]) {
            cost[m] = fol_cells_clone_cost(p);
            at[m++] = i;
        }
    }
    fol_dist_assign(m, cost, d->size, sub);
    for (size_t k = 0; k < m; k++)
        d->owner[at[k]] = sub[k];
    d->done = (int)(n - m);
    free(sub), free(cost), free(at);
    return FOL_OK;
}

/* This rank's clones of every kappa, kappa after kappa with no wait between them. */
static int run_parts(dist *d, fol_error *err)
{
    const fol_params *p = d->x->p;
    int rc = FOL_OK;
    for (int ki = 0; ki < p->cells.n_kappa && !rc && !d->stop && !d->rc; ki++) {
        int any = 0;
        for (int ci = 0; ci < p->cells.clones; ci++)
            any |= d->mine[ci] = d->owner[(size_t)ki * p->cells.clones + ci] == d->rank;
        if (!any)
            continue;
        d->ki = ki;
        fol_ensemble_hooks hooks = {.ctx = d, .stop = &d->stop, .mine = d->mine,
                                    .on_clone_done = d->rank ? worker_clone_done : root_clone_done,
                                    .poll = d->rank ? worker_poll : root_poll};
        fol_ensemble ens; /* every finished clone went through on_clone_done */
        rc = fol_ensemble_run(p, ki, &hooks, &ens, err);
        fol_ensemble_free(&ens);
    }
    return rc;
}

int fol_dist_cells(run_ctx *x, fol_error *err)
{
    dist d = {.x = x, .rank = x->rank, .size = x->ranks};
    int rc = plan(&d, err);
    if (!rc && !d.rank) { /* counted in clones: they cost the same (fol_cells_clone_cost) */
        d.total = x->p->cells.n_kappa * x->p->cells.clones;
        fol_progress_start(&d.pr, x->o->progress, "cells", d.total, "clones");
        fol_progress_detail(&d.pr, "%d of %d clones on %d ranks", d.done, d.total, d.size);
        d.pr.base = d.done;
    }
    if (!rc)
        rc = run_parts(&d, err);
    rc = d.rank ? worker_end(&d, rc, err) : root_end(&d, rc, err);
    for (size_t k = 0; k < d.nqueue; k++)
        free(d.queue[k].p);
    free(d.queue);
    free(d.out);
    free(d.owner);
    free(d.mine);
    free(d.ended);
    return rc;
}

/* MPI_Bcast from rank 0, waited for with naps: the ranks that wait for rank 0 (while it
 * steps a single clone, say) leave the cores to the ranks that compute (OpenMPI spins in a
 * blocking call). */
static void bcast(void *p, int count, MPI_Datatype type)
{
    MPI_Request req;
    MPI_Ibcast(p, count, type, 0, MPI_COMM_WORLD, &req);
    for (int done = 0;;) {
        MPI_Test(&req, &done, MPI_STATUS_IGNORE);
        if (done)
            return;
        nap();
    }
}

int fol_dist_all(run_ctx *x, int rc, fol_error *err)
{
    int mine = rc ? x->rank : x->ranks, first = x->ranks;
    MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
    if (first == x->ranks)
        return FOL_OK;
    int32_t code = rc;
    char msg[FOL_ERROR_MSG_MAX];
    snprintf(msg, sizeof msg, "%s", x->rank == first ? err->msg : "");
    MPI_Bcast(&code, 1, MPI_INT32_T, first, MPI_COMM_WORLD);
    MPI_Bcast(msg, sizeof msg, MPI_CHAR, first, MPI_COMM_WORLD);
    if (x->rank == first)
        return code;
    return fol_error_set(err, code, "rank %d of %d: %s", first, x->ranks, msg);
}

int fol_dist_agree(run_ctx *x, int rc, fol_error *err)
{
    int32_t v = rc;
    bcast(&v, 1, MPI_INT32_T);
    if (!v)
        return FOL_OK;
    char msg[FOL_ERROR_MSG_MAX];
    snprintf(msg, sizeof msg, "%s", x->rank ? "" : err->msg);
    bcast(msg, sizeof msg, MPI_CHAR);
    return x->rank ? fol_error_set(err, v, "%s", msg) : v;
}

/* Bytes from rank 0 to every rank in pieces of at most 1 GiB (MPI counts are ints). */
static void bcast_bytes(unsigned char *p, size_t n)
{
    for (size_t off = 0; off < n; off += (size_t)1 << 30) {
        size_t k = n - off < ((size_t)1 << 30) ? n - off : (size_t)1 << 30;
        bcast(p + off, (int)k, MPI_BYTE);
    }
}

int fol_dist_share(run_ctx *x, fol_error *err)
{
    const fol_params *p = x->p;
    fol_wbuf b = {0};
    for (int ki = 0; !x->rank && ki < p->cells.n_kappa; ki++)
        for (int ci = 0; ci < x->kr[ki].n_clones; ci++) {
            FOL_PUT(&b, (uint64_t)x->kr[ki].len[ci]);
            for (size_t i = 0; i < x->kr[ki].len[ci]; i++)
                fol_step_record_put(&b, &x->kr[ki].hist[ci][i]);
        }
    uint64_t n = b.oom ? UINT64_MAX : b.len;
    bcast(&n, 1, MPI_UINT64_T);
    if (n == UINT64_MAX) { /* rank 0 ran out of memory: every rank fails alike */
        free(b.p);
        return fol_error_set(err, FOL_ENOMEM, "out of memory sharing the clones' histories with the other ranks");
    }
    if (x->rank && !(b.p = malloc(n + 1))) /* rank 0 waits in the broadcast: end the job */
        MPI_Abort(MPI_COMM_WORLD, 1);
    bcast_bytes(b.p, (size_t)n);
    fol_rbuf r = {b.p, (size_t)n, 0, 0};
    int rc = FOL_OK;
    for (int ki = 0; x->rank && !rc && ki < p->cells.n_kappa; ki++)
        for (int ci = 0; !rc && ci < x->kr[ki].n_clones; ci++) {
            uint64_t len = fol_rbuf_u64(&r);
            free(x->kr[ki].hist[ci]);
            x->kr[ki].hist[ci] = malloc((len ? len : 1) * sizeof **x->kr[ki].hist);
            x->kr[ki].len[ci] = (size_t)len;
            if (r.bad || !x->kr[ki].hist[ci])
                rc = fol_error_set(err, FOL_ENOMEM, "out of memory for the shared histories");
            for (uint64_t i = 0; !rc && i < len; i++)
                fol_step_record_get(&r, &x->kr[ki].hist[ci][i]);
        }
    free(b.p);
    return rc;
}

#else /* a build without MPI runs on one rank: none of these is called */

int fol_dist_all(run_ctx *x, int rc, fol_error *err)
{
    (void)x, (void)err;
    return rc;
}

int fol_dist_cells(run_ctx *x, fol_error *err)
{
    (void)x;
    return fol_error_set(err, FOL_EINPUT, "this folia was built without MPI");
}

int fol_dist_agree(run_ctx *x, int rc, fol_error *err)
{
    (void)x, (void)err;
    return rc;
}

int fol_dist_share(run_ctx *x, fol_error *err)
{
    (void)x, (void)err;
    return FOL_OK;
}

#endif
