/* libFuzzer target: fol_sim_deserialize, the clone state inside a checkpoint.
 *
 * The first input byte picks a mode:
 *   even: the rest is the blob as is (exercises the header checks: magic, byte order,
 *         version, length, checksum, parameter hash);
 *   odd:  the rest is the blob with its header and checksum repaired (magic, version,
 *         byte order, the parameter hash of the fixed parameters below, payload length,
 *         FNV-1a checksum), so the fuzzer reaches the payload parser.
 * An accepted blob must serialise back to exactly the same bytes. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "folia/scene.h"
#include "folia/sim.h"

#define HEADER_BYTES 32

static const char *scene_text =
    "[scene]\nname = fuzz\nstages = cells\nseed = 3\n"
    "[cells]\ninitial = single\nkappa = 2\nstop_cells = 8\nstop_factor = 0\n";

static fol_params P;
static uint8_t header[HEADER_BYTES];

static uint64_t fnv1a(const uint8_t *p, size_t n)
{
    uint64_t h = 0xCBF29CE484222325ull;
    for (size_t i = 0; i < n; i++) {
        h ^= p[i];
        h *= 0x100000001B3ull;
    }
    return h;
}

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    fol_scene sc;
    fol_error err = {0};
    if (fol_scene_parse(&sc, scene_text, "fuzz_sim", NULL, 0, &err)) {
        fprintf(stderr, "fuzz_sim: %s\n", err.msg);
        abort();
    }
    P = sc.p;
    fol_scene_free(&sc);
    fol_sim *s;
    void *buf;
    size_t len;
    if (fol_sim_create(&s, &P, 0, 0, &err) || fol_sim_serialize(s, &buf, &len, &err)) {
        fprintf(stderr, "fuzz_sim: %s\n", err.msg);
        abort();
    }
    memcpy(header, buf, HEADER_BYTES);
    free(buf);
    fol_sim_destroy(s);
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1)
        return 0;
    int repair = data[0] & 1;
    size_t len = size - 1;
    uint8_t *b = malloc(len + 1);
    if (!b)
        return 0;
    memcpy(b, data + 1, len);
    if (repair && len >= HEADER_BYTES + 8) {
        uint64_t payload = len - HEADER_BYTES - 8;
        memcpy(b, header, 24);
        memcpy(b + 24, &payload, 8);
        uint64_t sum = fnv1a(b, len - 8);
        memcpy(b + len - 8, &sum, 8);
    }
    fol_sim *s = NULL;
    fol_error err = {0};
    int rc = fol_sim_deserialize(&s, &P, b, len, &err);
    if (rc) {
        if (s || !err.msg[0]) {
            fprintf(stderr, "fuzz_sim: refused (%d) without a message or with a state\n", rc);
            abort();
        }
    } else {
        void *out;
        size_t olen;
        if (fol_sim_serialize(s, &out, &olen, &err)) {
            fprintf(stderr, "fuzz_sim: accepted state does not serialise: %s\n", err.msg);
            abort();
        }
        if (olen != len || memcmp(out, b, len)) {
            fprintf(stderr, "fuzz_sim: accepted blob of %zu bytes serialises to %zu other bytes\n", len, olen);
            abort();
        }
        (void)fol_sim_finished(s);
        (void)fol_sim_clone(s);
        free(out);
        fol_sim_destroy(s);
    }
    free(b);
    return 0;
}
