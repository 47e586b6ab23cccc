/* folia: FNV-1a, the 64-bit checksum of checkpoint blobs and the parameter hash. */
#ifndef FOLIA_HASH_H
#define FOLIA_HASH_H

#include <stddef.h>
#include <stdint.h>

#define FOL_FNV_INIT 0xCBF29CE484222325ull

/* Hash h extended by n bytes of data (start from FOL_FNV_INIT). */
static inline uint64_t fol_fnv1a(uint64_t h, const void *data, size_t n)
{
    const unsigned char *p = data;
    for (size_t i = 0; i < n; i++) {
        h ^= p[i];
        h *= 0x100000001B3ull;
    }
    return h;
}

#endif
