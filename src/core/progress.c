/* progress: one bar (or plain lines) with an ETA from the work done so far. */
#include "core/progress.h"

#include <math.h>
#include <stdarg.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

double fol_wall_seconds(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* The integral of I(m) = (m/knee)^p1 (m <= knee), (m/knee)^p2 (above) from 0 to n. */
static double work_to(double n)
{
    const double k = FOL_PROGRESS_KNEE_CELLS, p1 = FOL_PROGRESS_ITER_EXP_SMALL, p2 = FOL_PROGRESS_ITER_EXP_LARGE;
    double x = n / k;
    if (x <= 1)
        return k * pow(x, p1 + 1) / (p1 + 1);
    return k / (p1 + 1) + k * (pow(x, p2 + 1) - 1) / (p2 + 1);
}

double fol_progress_clone_work(double n0, double n)
{
    return n > n0 ? work_to(n) - work_to(n0) : 0.0;
}

void fol_progress_start(fol_progress *p, FILE *f, const char *label, double total, const char *unit)
{
    memset(p, 0, sizeof *p);
    p->f = f;
    p->tty = f && isatty(fileno(f));
    snprintf(p->label, sizeof p->label, "%s", label);
    p->total = total > 0 ? total : 1;
    p->start = p->last = fol_wall_seconds();
    p->last_pct = -1;
    p->unit = unit;
}

void fol_progress_detail(fol_progress *p, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(p->detail, sizeof p->detail, fmt, ap);
    va_end(ap);
}

static void time_text(double s, char *buf, size_t n)
{
    if (!(s >= 0) || s > 1e7)
        snprintf(buf, n, "--:--");
    else if (s >= 3600)
        snprintf(buf, n, "%dh%02dm", (int)(s / 3600), (int)(s / 60) % 60);
    else
        snprintf(buf, n, "%02d:%02d", (int)(s / 60), (int)s % 60);
}

static void draw(fol_progress *p, double done, int final)
{
    double now = fol_wall_seconds(), el = now - p->start;
    double frac = done / p->total;
    if (frac > 1)
        frac = 1;
    double rate = el > 0 ? (done - p->base) / el : 0; /* of this process, not a resumed run's */
    char eta[32], elapsed[32];
    time_text(done >= p->total ? 0 : rate > 0 ? (p->total - done) / rate : -1, eta, sizeof eta);
    time_text(el, elapsed, sizeof elapsed);
    if (p->tty) {
        char bar[31];
        int fill = (int)(frac * 30);
        for (int i = 0; i < 30; i++)
            bar[i] = i < fill ? '#' : '.';
        bar[30] = '\0';
        /* \033[K clears what a longer detail left on the line */
        fprintf(p->f, "\r%s [%s] %5.1f%%  %s  %s ETA %s\033[K%s", p->label, bar, 100 * frac, p->detail, elapsed, eta,
                final ? "\n" : "");
        p->open = !final;
    } else {
        fprintf(p->f, "%s: %.1f%% (%s), %s elapsed, ETA %s\n", p->label, 100 * frac, p->detail, elapsed, eta);
    }
    fflush(p->f);
    p->last = now;
}

void fol_progress_update(fol_progress *p, double done)
{
    if (!p->f)
        return;
    double now = fol_wall_seconds();
    if (p->tty) {
        if (now - p->last >= 0.2)
            draw(p, done, 0);
        return;
    }
    int pct = (int)(100 * done / p->total);
    if (pct / 5 > p->last_pct / 5 || p->last_pct < 0 || now - p->last >= 30) { /* every 5 %, at least every 30 s */
        p->last_pct = pct;
        draw(p, done, 0);
    }
}

void fol_progress_finish(fol_progress *p, double done)
{
    if (!p->f)
        return;
    if (p->tty || p->last_pct < 100)
        draw(p, done, 1);
    p->last_pct = 100;
}

void fol_progress_break(fol_progress *p)
{
    if (p->f && p->open) {
        fputc('\n', p->f);
        fflush(p->f);
    }
    p->open = 0;
}
