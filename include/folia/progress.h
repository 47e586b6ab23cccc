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

/* The cost model of a growing clone: the work of growing it from n0 to n cells is
 * n^a - n0^a with a = FOL_PROGRESS_CELL_EXPONENT.  A step's cost grows faster than its
 * cell count (the relaxation's iterations grow with the clone too) and the count grows
 * exponentially with the steps, so the summed work goes as n^a; a = 1.15 is measured
 * (one cell to 100 .. 1600 cells: 0.24 .. 5.66 s, exponent 1.14; 10^4 to 10^5 cells in
 * bench_clone: 196 s and 2917 s, exponent 1.17; doc/performance.md). */
#define FOL_PROGRESS_CELL_EXPONENT 1.15
double fol_progress_clone_work(double n0, double n);

/* Wall-clock seconds (monotonic). */
double fol_wall_seconds(void);

#endif
