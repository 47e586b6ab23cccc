/* libFuzzer target: the scene parser with --set overrides.
 *
 * Input: a scene file, optionally followed by a line "--set" and then one override
 * ("section.key=value") per line.  Checks, besides "no crash, no sanitizer report":
 *   - a refused scene has a non-empty message;
 *   - an accepted scene's resolved text (what results and checkpoints store, and what
 *     `folia run --resume` re-parses) parses again and resolves to the same text --
 *     otherwise a resume without SCENE would refuse its own checkpoint. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "folia/run.h"
#include "folia/scene.h"

#define MAX_SETS 64

static void fail(const char *what, const char *a, const char *b)
{
    fprintf(stderr, "fuzz_scene: %s\n--- first ---\n%s\n--- second ---\n%s\n", what, a ? a : "", b ? b : "");
    abort(); /* the harness, not the library: tells libFuzzer this input is a finding */
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char *text = malloc(size + 1);
    if (!text)
        return 0;
    memcpy(text, data, size);
    text[size] = '\0';
    /* an embedded NUL ends the text as C sees it, as it would for a file read by folia */
    const char *sets[MAX_SETS];
    int n_sets = 0;
    char *sep = strstr(text, "\n--set\n");
    if (sep) {
        *sep = '\0';
        for (char *s = sep + 7; *s && n_sets < MAX_SETS;) {
            char *nl = strchr(s, '\n');
            if (nl)
                *nl = '\0';
            sets[n_sets++] = s;
            if (!nl)
                break;
            s = nl + 1;
        }
    }
    fol_scene sc;
    fol_error err = {0};
    int rc = fol_scene_parse(&sc, text, "fuzz.ini", sets, n_sets, &err);
    if (rc) {
        if (!err.msg[0])
            fail("refused without a message", text, NULL);
        free(text);
        return 0;
    }
    char *r1 = fol_scene_resolved_text(&sc);
    if (!r1)
        fail("resolved text is NULL", text, NULL);
    char buf[1024];
    for (size_t i = 0; i < fol_scene_param_count(); i++)
        fol_scene_format_value(&sc.p, i, buf, sizeof buf);
    (void)fol_run_memory_estimate(&sc.p, 2);
    char st[64];
    fol_stages_format(sc.p.stages, st, sizeof st);

    fol_scene sc2;
    fol_error err2 = {0};
    if (fol_scene_parse(&sc2, r1, "resolved.ini", NULL, 0, &err2))
        fail(err2.msg, text, r1);
    char *r2 = fol_scene_resolved_text(&sc2);
    if (!r2 || strcmp(r1, r2))
        fail("resolved text does not round-trip", r1, r2);
    free(r2);
    fol_scene_free(&sc2);
    free(r1);
    fol_scene_free(&sc);
    free(text);
    return 0;
}
