/* folia: progress of long runs on a stream (stderr from the CLI).
 *
 * One bar for a whole stage: progress is counted in units of expected work (for the cells
 * stage, fol_progress_clone_work), so the ETA is the remaining work at the rate measured
 * so far.  On a terminal the bar is redrawn in place at most ~5 times a second; otherwise a
 * plain line every 5 percent and at least every 30 s.  A NULL stream means quiet. */
#ifndef FOLIA_PROGRESS_H
#define FOLIA_PROGRESS_H

#include <stdio.h>

typedef struct fol_progress {
    FILE *f;            /* NULL: quiet */
    int tty;
    int open;           /* a bar is drawn on the terminal's current line (no newline yet) */
    char label[64];
    char detail[160];   /* what is running now ("kappa 2 (2 of 3), clone 5 of 300") */
    double total;
    double base;        /* progress already made when this run started (a resume) */
    double start, last; /* wall-clock seconds */
    int last_pct;       /* last percentage printed (non-tty) */
    const char *unit;   /* what total counts, for the plain line ("clones", "steps", "work") */
} fol_progress;

void fol_progress_start(fol_progress *p, FILE *f, const char *label, double total, const char *unit);
/* The text after the percentage, until set again (printf format). */
void fol_progress_detail(fol_progress *p, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
void fol_progress_update(fol_progress *p, double done);
void fol_progress_finish(fol_progress *p, double done);
/* End the bar's line (a terminal's bar has none while it runs), so a message printed now
 * (a warning, the interruption) stands on its own line; the bar goes on below it. */
void fol_progress_break(fol_progress *p);

/* The cost model of a growing clone.  A step of a clone of m cells costs m x I(m), I the
 * relaxation iterations per step (an iteration costs ~ m), and the count grows
 * exponentially with the steps (dm/ds ~ m), so growing it from n0 to n cells costs
 * W = integral of I(m) dm from n0 to n.  Measured (kappa 2, one cell to 10^5 cells under
 * the default relaxation, relax.calm_steps 3): I(m) ~ m^1.7 up to a knee at about 80
 * cells, then ~ m^0.35 (1 480 force evaluations per step at 128-256 cells, 3 300 at 2-4 k,
 * 11 300 above 64 k).  With the sum of cells x evaluations as the clock (it followed the
 * wall time within 5 % from 100 to 1600 cells), the ETA is within 0.92 .. 1.15 of the
 * truth from 10 % on, one cell to 10^5 (doc/performance.md; ADR's I(m) ~ m^0.15). */
#define FOL_PROGRESS_KNEE_CELLS 80.0
#define FOL_PROGRESS_ITER_EXP_SMALL 1.7
#define FOL_PROGRESS_ITER_EXP_LARGE 0.35
double fol_progress_clone_work(double n0, double n);

/* Wall-clock seconds (monotonic). */
double fol_wall_seconds(void);

#endif
