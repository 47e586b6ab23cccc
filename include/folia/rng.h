/* folia: independent reproducible random streams (Philox4x32-10).
 *
 * Generator: Philox4x32-10 (Salmon et al., SC'11), a counter-based generator.  A stream
 * is (key, stream word, block counter): the key is splitmix64(scene seed); the stream word
 * packs (purpose, kappa index, clone index), so two streams of one seed never overlap
 * (Philox is a bijection of the counter for a fixed key).  The whole state is a few plain
 * integers (fol_rng_save / fol_rng_load), so checkpoints restore it exactly.  Nothing
 * here depends on threads: a stream belongs to one simulation. */
#ifndef FOLIA_RNG_H
#define FOLIA_RNG_H

#include <stddef.h>
#include <stdint.h>

#include "folia/api.h"
#include "folia/error.h"

/* What a stream is for.  Each purpose of each simulation has its own stream. */
enum fol_stream_purpose {
    FOL_STREAM_SIZES = 0,      /* initial g of eqn 1 */
    FOL_STREAM_RATES = 1,      /* growth rates of eqn 2 */
    FOL_STREAM_DIRECTIONS = 2, /* division directions of eqn 5 */
    FOL_STREAM_MARKERS = 3,    /* which daughter keeps the fiducial marker */
    FOL_STREAM_PLANES = 4      /* division-plane statistics (Fig 4): the planes stage and
                                * `folia vmf`, stream (seed, kappa index, 0, planes) */
};

typedef struct fol_rng {
    uint32_t key[2];   /* from the scene seed */
    uint32_t ctr[4];   /* ctr[0..1]: block counter (low, high); ctr[2..3]: stream word */
    uint32_t buf[4];   /* output of the last block */
    int used;          /* 32-bit words of buf already consumed (4: buffer empty) */
} fol_rng;

/* Number of 64-bit words of a saved stream state. */
#define FOL_RNG_STATE_WORDS 4

/* Stream for (seed, kappa index, clone index, purpose).  kappa_index and clone_index
 * must lie in [0, 2^24) and [0, 2^32), purpose in [0, 256); returns FOL_EINPUT else. */
FOL_API int fol_rng_init(fol_rng *r, uint64_t seed, int kappa_index, long clone_index, int purpose,
                         fol_error *err);

/* The Philox4x32-10 block function (exposed for known-answer tests). */
FOL_API void fol_philox4x32_10(const uint32_t ctr[4], const uint32_t key[2], uint32_t out[4]);

/* splitmix64 finaliser: a bijective 64-bit mix (also used for hashing). */
FOL_API uint64_t fol_splitmix64(uint64_t x);

FOL_API uint32_t fol_rng_u32(fol_rng *r);
FOL_API uint64_t fol_rng_u64(fol_rng *r);
/* Uniform on the open interval (0, 1), 53 random bits; never 0 or 1. */
FOL_API double fol_rng_uniform(fol_rng *r);
/* Standard normal (Box-Muller, one value per two uniforms; exact). */
FOL_API double fol_rng_normal(fol_rng *r);

/* Checkpointing: the state as FOL_RNG_STATE_WORDS integers, and back. */
FOL_API void fol_rng_save(const fol_rng *r, uint64_t out[FOL_RNG_STATE_WORDS]);
FOL_API int fol_rng_load(fol_rng *r, const uint64_t in[FOL_RNG_STATE_WORDS], fol_error *err);

#endif
