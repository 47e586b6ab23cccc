/* folia internal: loops that run in parallel only when that pays.
 *
 * An `omp parallel for if (false)` still enters libgomp: inside an ensemble (each clone
 * relaxing on its own thread of an outer parallel region) those inactive nested regions
 * cost a team start and futex wake-ups per call, which dominated the run time (710 916
 * futex calls for a 12-clone default run).  FOL_FOR(var, n, worth, body) branches in C
 * instead: a parallel loop over var = 0..n-1 when `worth` holds outside any parallel
 * region, else a plain loop.  The body is the same code in both branches. */
#ifndef FOLIA_PAR_H
#define FOLIA_PAR_H

#include <omp.h>

#define FOL_FOR(var, n, worth, ...)                                                      \
    do {                                                                                 \
        long fol_n_ = (long)(n);                                                         \
        if ((worth) && !omp_in_parallel()) {                                             \
            _Pragma("omp parallel for schedule(static)")                                 \
            for (long var = 0; var < fol_n_; var++) { __VA_ARGS__ }                      \
        } else {                                                                         \
            for (long var = 0; var < fol_n_; var++) { __VA_ARGS__ }                      \
        }                                                                                \
    } while (0)

/* For a whole parallel region: true when it should run with a team. */
static inline int fol_par_worth(long n, long min) { return n >= min && !omp_in_parallel(); }

/* A barrier of a team of nt threads; none for one (code that runs as a team of nt in
 * a parallel region or alone outside one, where an orphaned barrier would bind to an
 * enclosing region, e.g. an ensemble's). */
static inline void fol_par_sync(int nt)
{
    if (nt > 1) {
        _Pragma("omp barrier")
    }
}

/* The threads that an OpenMP-threaded library called next may use (OpenBLAS, MUMPS's dense
 * kernels): they read the calling task's nthreads ICV, which no argument of theirs sets
 * and openblas_set_num_threads would set for the whole process instead.  So this is the
 * one place where folia sets the ICV: for the calling task only (a parallel region's
 * other threads keep theirs), always restored with fol_lib_threads_end(saved) before the
 * folia call that set it returns. */
static inline int fol_lib_threads_begin(int threads)
{
    int saved = omp_get_max_threads();
    omp_set_num_threads(threads >= 1 ? threads : 1);
    return saved;
}

static inline void fol_lib_threads_end(int saved) { omp_set_num_threads(saved); }

#endif
