/* bench_vmf: vMF direction samples per second (eqn 5) for both samplers.
 * usage: bench_vmf [--samples N] ; one JSON object per (sampler, kappa) line. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "folia/params.h"
#include "folia/vmf.h"

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

int main(int argc, char **argv)
{
    long n = 2000000;
    for (int i = 1; i < argc; i++)
        if (!strcmp(argv[i], "--samples") && i + 1 < argc)
            n = atol(argv[++i]);
    if (n < 1) {
        fprintf(stderr, "bench_vmf: --samples must be >= 1\n");
        return 2;
    }
    const double kappas[] = {0.0, 2.0, 16.0, 1e4, 1e8};
    const double mu[3] = {1.0, 0.0, 0.0};
    for (int s = 0; s < 2; s++)
        for (size_t k = 0; k < sizeof kappas / sizeof kappas[0]; k++) {
            fol_rng r;
            fol_rng_init(&r, 1, 0, 0, FOL_STREAM_DIRECTIONS, NULL);
            double acc = 0.0, t0 = now();
            for (long i = 0; i < n; i++) {
                double x[3];
                fol_vmf_sample(&r, mu, kappas[k], s, x);
                acc += x[0];
            }
            double dt = now() - t0;
            printf("{\"bench\": \"vmf\", \"sampler\": \"%s\", \"kappa\": %g, \"samples\": %ld, "
                   "\"seconds\": %.6f, \"samples_per_s\": %.4g, \"mean_cos\": %.6f}\n",
                   s ? "inverse" : "wood", kappas[k], n, dt, n / dt, acc / n);
        }
    return 0;
}
