/* folia: progress of long runs on a stream (stderr from the CLI).
 *
 * On a terminal: a bar with rate and ETA, redrawn in place at most ~5 times a second;
 * otherwise a plain line every 5 percent.  A NULL stream means quiet. */
#ifndef FOLIA_PROGRESS_H
#define FOLIA_PROGRESS_H

#include <stdio.h>

typedef struct fol_progress {
    FILE *f;            /* NULL: quiet */
    int tty;
    char label[64];
    double total;
    double base;        /* progress already made when this run started (a resume) */
    double start, last; /* wall-clock seconds */
    int last_pct;       /* last percentage printed (non-tty) */
    const char *unit;   /* "clones", "steps", ... */
} fol_progress;

void fol_progress_start(fol_progress *p, FILE *f, const char *label, double total, const char *unit);
void fol_progress_update(fol_progress *p, double done);
void fol_progress_finish(fol_progress *p, double done);

/* Wall-clock seconds (monotonic). */
double fol_wall_seconds(void);

#endif
