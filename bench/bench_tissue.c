/* bench_tissue: time and accuracy of one onset point of the numerical tissue model
 * against its degrees of freedom.  One JSON object per line:
 *   {"bench":"tissue", "mu_ratio":..., "nx":..., "nf":..., "ns":..., "dofs":...,
 *    "eps":..., "eps_analytic":..., "rel_error":..., "seconds":..., "cpu":..., ...}
 * Usage: bench_tissue [--mu R]... [--full] [--nu NU] [--loading compression|film-growth|bilayer-growth]
 *                     [--model both|reduced|cell] [--repeat N]
 *                     [--meshes NX/NF/NS,...] [--tol T] [--dim 2|3] [--eps-ratio C]
 *                     [--radius R1,R2,...] [--postbuckle FROM,TO,N,AMPLITUDE] [--set KEY=VALUE]...
 * --radius: the cylinder (Fig 9d) at each outer radius R h, one row per radius with
 *   rel_flat, the difference to the flat cell's onset on the same mesh and loading;
 * --postbuckle: one row per continuation step (t / t_c, amplitude, Newton iterations, CPU
 *   s of the step: the first includes the onset search and the start) and a summary row
 *   with the time of the whole run (onset included) and of the steps after the first;
 *   --set post_control=amplitude for amplitude control (doc/tissue.md).
 * --model: each point by the reduced model (one Fourier mode at a time; "model":"reduced",
 *   seconds the fastest of --repeat N runs (default 5) on one thread, evals its
 *   determinants; nx is not used), by the cell ("model":"cell", with rel_reduced, its
 *   difference to the reduced model on the same X3 mesh), or both (default).
 * peak_mib is the process's peak RSS so far (rank 0; monotone over the rows).
 * Defaults: mu 1, 10, 100; meshes 16/2/16, 24/3/24, 32/4/32, 48/6/48, 64/8/64; SRI; nu
 * 0.4999; tol 1e-7.  Runs under mpirun -np N (rank 0 prints).  Never asserts time. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "folia/params.h"
#include "folia/stability.h"
#include "folia/tissue.h"

/* peak resident memory of the process so far [MiB] (VmHWM) */
static double peak_mib(void)
{
    FILE *f = fopen("/proc/self/status", "r");
    char line[256];
    double kb = 0.0;
    while (f && fgets(line, sizeof line, f))
        if (!strncmp(line, "VmHWM:", 6))
            kb = atof(line + 6);
    if (f)
        fclose(f);
    return kb / 1024.0;
}

static double cpu(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

/* the onset of p at each radius of the list (the cylinder), against the flat cell's */
static int curved_rows(fol_tissue_params p, const char *radii, fol_error *e)
{
    fol_tissue_result flat, r;
    int rc = fol_tissue_onset(&p, &flat, e);
    for (const char *s = radii; *s && !rc;) {
        char *end;
        p.geometry = FOL_TISSUE_CYLINDER;
        p.radius = strtod(s, &end);
        s = *end == ',' ? end + 1 : end;
        double c0 = cpu();
        if ((rc = fol_tissue_onset(&p, &r, e)))
            break;
        if (fol_tissue_is_root())
            printf("{\"bench\":\"tissue_curved\",\"loading\":\"%s\",\"mu_ratio\":%g,\"radius\":%g,\"nx\":%d,"
                   "\"nf\":%d,\"ns\":%d,\"el_x\":%d,\"dofs\":%ld,\"eps\":%.9f,\"eps_flat\":%.9f,\"rel_flat\":%.3e,"
                   "\"kh\":%.6f,\"wave_m\":%d,\"steps\":%d,\"seconds\":%.3f,\"cpu\":%.3f}\n",
                   fol_tissue_loading_name(p.loading), p.mu_ratio, p.radius, p.nx, p.nf, p.ns, r.el_x, r.dofs, r.eps_xx,
                   flat.eps_xx, r.eps_xx / flat.eps_xx - 1.0, r.kh, r.wave_m, r.steps, r.seconds, cpu() - c0);
        fflush(stdout);
    }
    return rc;
}

/* CPU time at each step's frame (rank 0): the step's time is the difference to the
 * previous one (the first: the onset search and the start) */
typedef struct ticks {
    int n, cap;
    double *cpu;
} ticks;

static int tick(void *ctx, const fol_tissue_post_step *st, const fol_tissue_frame *fr, fol_error *e)
{
    (void)st, (void)fr, (void)e;
    ticks *t = ctx;
    if (t->n < t->cap)
        t->cpu[t->n++] = cpu();
    return 0;
}

/* the post-buckling path of p: a row per step and a summary */
static int post_rows(const fol_tissue_params *p, const char *spec, fol_error *e)
{
    double from = 0.9, to = 1.2, amp = 1e-2;
    int n = 13;
    if (sscanf(spec, "%lf,%lf,%d,%lf", &from, &to, &n, &amp) < 3 || n < 2 || n > 1000)
        return fol_error_set(e, FOL_EINPUT, "bench_tissue: --postbuckle FROM,TO,N[,AMPLITUDE], not '%s'", spec);
    fol_tissue_post_step *st = calloc((size_t)n, sizeof *st);
    fol_tissue_result r;
    if (!st)
        return fol_error_set(e, FOL_ENOMEM, "bench_tissue: out of memory");
    ticks tk = {.cap = n, .cpu = calloc((size_t)n, sizeof(double))};
    double c0 = cpu();
    int rc = tk.cpu ? fol_tissue_postbuckle(p, from, to, n, amp, &r, st, tick, &tk, e)
                    : fol_error_set(e, FOL_ENOMEM, "bench_tissue: out of memory");
    double c1 = cpu();
    int its = 0;
    for (int k = 0; k < n && (!rc || st[k].t > 0) && fol_tissue_is_root(); k++) { /* a failed run: the steps it made */
        its += k ? st[k].newton_its : 0;
        printf("{\"bench\":\"tissue_post\",\"control\":\"%s\",\"step\":%d,\"factor\":%.5f,\"t\":%.7f,\"g1\":%.6f,"
               "\"amplitude\":%.6f,\"newton_its\":%d,\"n_neg\":%d,\"alignment\":%.3e,\"cpu\":%.3f}\n",
               p->post_control ? "amplitude" : "load", k, st[k].factor, st[k].t, st[k].g[0], st[k].amplitude,
               st[k].newton_its, st[k].n_neg, st[k].alignment, k < tk.n ? tk.cpu[k] - (k ? tk.cpu[k - 1] : c0) : 0.0);
    }
    /* the steps after the first (the start is the same for both controls) */
    if (!rc && fol_tissue_is_root())
        printf("{\"bench\":\"tissue_post_run\",\"control\":\"%s\",\"geometry\":%d,\"radius\":%g,\"loading\":\"%s\","
               "\"mu_ratio\":%g,\"dofs\":%ld,\"t_c\":%.7f,\"steps\":%d,\"amplitude_imperfection\":%g,\"cpu\":%.3f,"
               "\"cpu_continuation\":%.3f,\"newton_its_continuation\":%d,\"peak_mib\":%.0f}\n",
               p->post_control ? "amplitude" : "load", p->geometry, p->radius, fol_tissue_loading_name(p->loading),
               p->mu_ratio, r.dofs, 0.5 * (r.t_lo + r.t_hi), n, amp, c1 - c0, tk.n == n ? tk.cpu[n - 1] - tk.cpu[0] : 0.0,
               its, peak_mib());
    free(tk.cpu);
    free(st);
    return rc;
}

int main(int argc, char **argv)
{
    double mus[16];
    int n_mu = 0, full = 0, loading = FOL_TISSUE_COMPRESSION;
    double nu = 0.4999, tol = 1e-7, ratio = -1.0;
    int dim = 2;
    const char *meshes = "16/2/16,24/3/24,32/4/32,48/6/48,64/8/64", *radii = NULL, *post = NULL;
    const char *sets[16];
    int n_set = 0, models = 3, repeat = 5; /* models: 1 reduced, 2 cell, 3 both */
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--mu") && i + 1 < argc && n_mu < 16)
            mus[n_mu++] = atof(argv[++i]);
        else if (!strcmp(argv[i], "--full"))
            full = 1;
        else if (!strcmp(argv[i], "--nu") && i + 1 < argc)
            nu = atof(argv[++i]);
        else if (!strcmp(argv[i], "--tol") && i + 1 < argc)
            tol = atof(argv[++i]);
        else if (!strcmp(argv[i], "--dim") && i + 1 < argc)
            dim = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--eps-ratio") && i + 1 < argc)
            ratio = atof(argv[++i]);
        else if (!strcmp(argv[i], "--meshes") && i + 1 < argc)
            meshes = argv[++i];
        else if (!strcmp(argv[i], "--loading") && i + 1 < argc) {
            i++;
            loading = !strcmp(argv[i], "film-growth")      ? FOL_TISSUE_FILM_GROWTH
                      : !strcmp(argv[i], "bilayer-growth") ? FOL_TISSUE_BILAYER_GROWTH
                                                           : FOL_TISSUE_COMPRESSION;
        } else if (!strcmp(argv[i], "--radius") && i + 1 < argc)
            radii = argv[++i];
        else if (!strcmp(argv[i], "--postbuckle") && i + 1 < argc)
            post = argv[++i];
        else if (!strcmp(argv[i], "--model") && i + 1 < argc) {
            i++;
            models = !strcmp(argv[i], "reduced") ? 1 : !strcmp(argv[i], "cell") ? 2 : 3;
        } else if (!strcmp(argv[i], "--repeat") && i + 1 < argc)
            repeat = atoi(argv[++i]) > 0 ? atoi(argv[i]) : 1;
        else if (!strcmp(argv[i], "--set") && i + 1 < argc && n_set < 16)
            sets[n_set++] = argv[++i];
        else {
            fprintf(stderr, "bench_tissue: unknown argument '%s'\n", argv[i]);
            return 2;
        }
    }
    if (!n_mu) {
        mus[n_mu++] = 1.0;
        mus[n_mu++] = 10.0;
        mus[n_mu++] = 100.0;
    }
    fol_error e;
    if (fol_tissue_init(&e)) {
        fprintf(stderr, "bench_tissue: %s\n", e.msg);
        return 1;
    }
    int rc = 0;
    for (int m = 0; m < n_mu && !rc; m++)
        for (const char *s = meshes; *s && !rc;) {
            int nx, nf, ns, used = 0;
            if (sscanf(s, "%d/%d/%d%n", &nx, &nf, &ns, &used) != 3) {
                fprintf(stderr, "bench_tissue: bad mesh list at '%s'\n", s);
                rc = 2;
                break;
            }
            s += used + (s[used] == ',');
            fol_tissue_params p;
            fol_tissue_defaults(&p);
            p.mu_ratio = mus[m];
            p.loading = loading;
            p.nx = nx;
            p.nf = nf;
            p.ns = ns;
            p.nu = nu;
            p.tol = tol;
            p.integration = full ? FOL_TISSUE_FULL : FOL_TISSUE_SRI;
            p.dim = dim;
            if (ratio >= 0) {
                p.path = FOL_PATH_RATIO;
                p.path_value = ratio;
            }
            for (int k = 0; k < n_set && !rc; k++) {
                char key[64];
                const char *eq = strchr(sets[k], '=');
                snprintf(key, sizeof key, "%.*s", eq ? (int)(eq - sets[k]) : 0, sets[k]);
                rc = fol_tissue_set(&p, strncmp(key, "tissue.", 7) ? key : key + 7, eq ? eq + 1 : "", &e);
            }
            if (!rc && (radii || post)) {
                rc = radii ? curved_rows(p, radii, &e) : post_rows(&p, post, &e);
                if (rc)
                    fprintf(stderr, "bench_tissue: %s\n", e.msg);
                continue;
            }
            fol_tissue_result r, red = {0};
            for (int k = 0; k < repeat && (models & 1) && !rc; k++) {
                fol_tissue_result q;
                if ((rc = fol_tissue_reduced_onset(&p, &q, &e)))
                    fprintf(stderr, "bench_tissue: %s\n", e.msg);
                else if (k == 0 || q.seconds < red.seconds)
                    red = q;
            }
            if (rc)
                break;
            if ((models & 1) && fol_tissue_is_root())
                printf("{\"bench\":\"tissue\",\"model\":\"reduced\",\"dim\":%d,\"eps_ratio\":%g,\"loading\":\"%s\",\"mu_ratio\":%g,"
                       "\"integration\":\"%s\",\"nu\":%g,\"nf\":%d,\"ns\":%d,\"dofs\":%ld,\"eps\":%.9f,\"eps_yy\":%.9f,"
                       "\"eps_analytic\":%.9f,\"rel_error\":%.3e,\"kh\":%.6f,\"rho_h\":%.6f,\"mode\":\"%s\",\"tie\":%d,"
                       "\"evals\":%ld,\"seconds\":%.4f}\n",
                       dim, ratio < 0 ? 0.0 : ratio, fol_tissue_loading_name(loading), p.mu_ratio, full ? "full" : "sri", nu,
                       nf, ns, red.dofs, red.eps_xx, red.eps_yy, red.eps_analytic, red.eps_xx / red.eps_analytic - 1.0,
                       red.kh, red.rho_h, fol_mode_name(red.mode), red.tie, red.evals, red.seconds);
            fflush(stdout);
            if (!(models & 2))
                continue;
            double c0 = cpu();
            if (rc || (rc = fol_tissue_onset(&p, &r, &e))) {
                fprintf(stderr, "bench_tissue: %s\n", e.msg);
                break;
            }
            double c1 = cpu();
            if (fol_tissue_is_root())
                printf("{\"bench\":\"tissue\",\"model\":\"cell\",\"rel_reduced\":%.3e,\"dim\":%d,\"eps_ratio\":%g,\"loading\":\"%s\",\"mu_ratio\":%g,\"integration\":\"%s\",\"nu\":%g,"
                       "\"nx\":%d,\"nf\":%d,\"ns\":%d,\"dofs\":%ld,\"eps\":%.9f,\"eps_analytic\":%.9f,"
                       "\"rel_error\":%.3e,\"kh\":%.6f,\"mode\":%d,\"steps\":%d,\"newton_its\":%d,"
                       "\"ranks\":%d,\"seconds\":%.3f,\"cpu\":%.3f,\"eps_yy\":%.9f,\"rho_h\":%.6f,\"peak_mib\":%.0f}\n",
                       (models & 1) ? r.eps_xx / red.eps_xx - 1.0 : NAN, dim, ratio < 0 ? 0.0 : ratio,
                       fol_tissue_loading_name(loading), p.mu_ratio, full ? "full" : "sri", nu, nx, nf, ns, r.dofs,
                       r.eps_xx, r.eps_analytic, (r.eps_xx - r.eps_analytic) / r.eps_analytic, r.kh, r.mode,
                       r.steps, r.newton_its, r.ranks, r.seconds, c1 - c0, r.eps_yy, r.rho_h, peak_mib());
            fflush(stdout);
        }
    fol_tissue_finalize();
    return rc;
}
