/* libFuzzer target: reading a result or checkpoint file, from raw bytes (opt-in: this
 * mostly fuzzes libhdf5's own decoder, see README.md; fuzz_h5 is the default target).
 *
 * The input bytes are written to a file, which is then read the ways folia reads one:
 *   - `folia info` (fol_h5_summary, as text and as JSON);
 *   - `folia run --resume` without SCENE: the scene is parsed from /scene/resolved
 *     (fol_run_checkpoint_scene), and when that scene is a cheap single-clone run, fol_run
 *     resumes from the file (the checkpoint checks, /checkpoint/sim, the frames) and
 *     finishes the run into a scratch directory. */
#include <dirent.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "folia/io.h"
#include "folia/run.h"
#include "folia/scene.h"
#include "fuzz_file.h"


int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    fuzz_scratch_init();
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    FILE *f = fopen(in_path, "wb");
    if (!f)
        abort();
    if (size && fwrite(data, 1, size, f) != size)
        abort();
    fclose(f);
    fuzz_read_and_resume(in_path, out_path, dir, devnull);
    return 0;
}
