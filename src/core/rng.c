/* folia: the Philox4x32-10 streams of folia/rng.h. */
#include "folia/rng.h"

#include <math.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

uint64_t fol_splitmix64(uint64_t x)
{
    x += 0x9E3779B97F4A7C15ull;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
    return x ^ (x >> 31);
}

/* Philox4x32-10, as in Random123 (Salmon, Moraes, Dror, Shaw, SC'11). */
void fol_philox4x32_10(const uint32_t ctr[4], const uint32_t key[2], uint32_t out[4])
{
    uint32_t c0 = ctr[0], c1 = ctr[1], c2 = ctr[2], c3 = ctr[3];
    uint32_t k0 = key[0], k1 = key[1];
    for (int round = 0; round < 10; round++) {
        if (round > 0) {
            k0 += 0x9E3779B9u;
            k1 += 0xBB67AE85u;
        }
        uint64_t p0 = (uint64_t)0xD2511F53u * c0;
        uint64_t p1 = (uint64_t)0xCD9E8D57u * c2;
        uint32_t hi0 = (uint32_t)(p0 >> 32), lo0 = (uint32_t)p0;
        uint32_t hi1 = (uint32_t)(p1 >> 32), lo1 = (uint32_t)p1;
        c0 = hi1 ^ c1 ^ k0;
        c1 = lo1;
        c2 = hi0 ^ c3 ^ k1;
        c3 = lo0;
    }
    out[0] = c0; out[1] = c1; out[2] = c2; out[3] = c3;
}

int fol_rng_init(fol_rng *r, uint64_t seed, int kappa_index, long clone_index, int purpose,
                 fol_error *err)
{
    if (kappa_index < 0 || kappa_index >= (1 << 24))
        return fol_error_set(err, FOL_EINPUT, "rng: kappa index %d outside [0, 2^24)", kappa_index);
    if (clone_index < 0 || (unsigned long)clone_index > 0xFFFFFFFFul)
        return fol_error_set(err, FOL_EINPUT, "rng: clone index %ld outside [0, 2^32)", clone_index);
    if (purpose < 0 || purpose > 255)
        return fol_error_set(err, FOL_EINPUT, "rng: stream purpose %d outside [0, 256)", purpose);
    memset(r, 0, sizeof *r);
    uint64_t k = fol_splitmix64(seed);
    r->key[0] = (uint32_t)k;
    r->key[1] = (uint32_t)(k >> 32);
    /* The stream word is part of the counter: distinct streams never share a block. */
    r->ctr[2] = (uint32_t)clone_index;
    r->ctr[3] = ((uint32_t)purpose << 24) | (uint32_t)kappa_index;
    r->used = 4;
    return FOL_OK;
}

static void refill(fol_rng *r)
{
    fol_philox4x32_10(r->ctr, r->key, r->buf);
    if (++r->ctr[0] == 0)
        ++r->ctr[1];
    r->used = 0;
}

uint32_t fol_rng_u32(fol_rng *r)
{
    if (r->used >= 4)
        refill(r);
    return r->buf[r->used++];
}

uint64_t fol_rng_u64(fol_rng *r)
{
    uint64_t hi = fol_rng_u32(r);
    uint64_t lo = fol_rng_u32(r);
    return (hi << 32) | lo;
}

double fol_rng_uniform(fol_rng *r)
{
    /* (k + 1/2) 2^-53, k in [0, 2^53): strictly inside (0, 1), symmetric about 1/2. */
    return ((double)(fol_rng_u64(r) >> 11) + 0.5) * 0x1.0p-53;
}

double fol_rng_normal(fol_rng *r)
{
    double u1 = fol_rng_uniform(r);
    double u2 = fol_rng_uniform(r);
    return sqrt(-2.0 * log(u1)) * cos(2.0 * M_PI * u2);
}

void fol_rng_save(const fol_rng *r, uint64_t out[FOL_RNG_STATE_WORDS])
{
    out[0] = (uint64_t)r->key[0] | ((uint64_t)r->key[1] << 32);
    out[1] = (uint64_t)r->ctr[0] | ((uint64_t)r->ctr[1] << 32);
    out[2] = (uint64_t)r->ctr[2] | ((uint64_t)r->ctr[3] << 32);
    out[3] = (uint64_t)r->used;
}

int fol_rng_load(fol_rng *r, const uint64_t in[FOL_RNG_STATE_WORDS], fol_error *err)
{
    if (in[3] > 4)
        return fol_error_set(err, FOL_EINPUT, "rng: saved state has %llu used words (max 4)",
                             (unsigned long long)in[3]);
    if (in[3] < 4 && in[1] == 0)
        return fol_error_set(err, FOL_EINPUT, "rng: saved state has a live buffer but no block drawn");
    memset(r, 0, sizeof *r);
    r->key[0] = (uint32_t)in[0];
    r->key[1] = (uint32_t)(in[0] >> 32);
    r->ctr[2] = (uint32_t)in[2];
    r->ctr[3] = (uint32_t)(in[2] >> 32);
    r->used = (int)in[3];
    if (r->used < 4) {
        /* Regenerate the live buffer: it is the block before the counter. */
        uint64_t prev = in[1] - 1;
        r->ctr[0] = (uint32_t)prev;
        r->ctr[1] = (uint32_t)(prev >> 32);
        fol_philox4x32_10(r->ctr, r->key, r->buf);
    }
    r->ctr[0] = (uint32_t)in[1];
    r->ctr[1] = (uint32_t)(in[1] >> 32);
    return FOL_OK;
}
