/* folia: scene files (INI, parsed with libinih), their validation and defaults.
 *
 * A scene names the stages it runs and holds their parameters in sections.  Every
 * parameter is described once, in the table of src/params/param_table.c: name, unit, default,
 * allowed range and one line of documentation; the README's scene reference is
 * generated from that table (`folia help scene`), and a test checks they agree. */
#ifndef FOLIA_SCENE_H
#define FOLIA_SCENE_H

#include <stdint.h>
#include <stdio.h>

#include "folia/api.h"
#include "folia/error.h"
#include "folia/params.h"

typedef struct fol_scene {
    char path[1024];      /* file the scene came from ("<string>" for in-memory text) */
    char *text;           /* the scene file as read (malloc'd) */
    fol_params p;         /* every parameter, SI units, defaults filled in */
    char *unused;         /* parameters set (in the file or by --set) that none of the
                           * scene's stages reads, one "[section] key (where)" a line, or
                           * NULL: a command warns about them (malloc'd) */
    int *set_line;        /* per parameter (fol_scene_param_count): 0 default, > 0 the line
                           * of the file that set it, -1 --set (malloc'd; messages name it) */
} fol_scene;

/* Fill p with the documented defaults of every parameter. */
FOL_API void fol_params_defaults(fol_params *p);

/* FNV-1a hash of the parameters that shape a clone's trajectory (the table's TRAJ
 * role: seed, stages, mechanics, relaxation, growth and division, kappa list, fit
 * interval); a clone checkpoint carries it and is refused under another. */
FOL_API uint64_t fol_params_trajectory_hash(const fol_params *p);

/* Parse a scene file, then apply overrides "section.key=value" (same checks, reported
 * as coming from --set).  Any bad input: FOL_EINPUT, with a message naming the file,
 * line, key, what was found and what is allowed; sc is then left freed. */
FOL_API int fol_scene_load(fol_scene *sc, const char *path, const char *const *overrides,
                           int n_overrides, fol_error *err);

/* A command-line option that stands for scene parameter [section] key: value parsed
 * into *p with the table's type and range (the same values a scene accepts), the error
 * naming `option` ("--bins: [planes] bins = '0': out of range; expected ..."). */
FOL_API int fol_scene_option(fol_params *p, const char *option, const char *section, const char *key, const char *value,
                             fol_error *err);

/* The same from a string (label names it in messages). */
FOL_API int fol_scene_parse(fol_scene *sc, const char *text, const char *label,
                            const char *const *overrides, int n_overrides, fol_error *err);

FOL_API void fol_scene_free(fol_scene *sc);

/* Keep in sc->unused only the parameters --set gave: a scene read back from a checkpoint's
 * resolved text sets every parameter, and only the overrides are the user's to hear about. */
FOL_API void fol_scene_unused_options_only(fol_scene *sc);

/* Parameter table, for docs and for writing every parameter into results. */
typedef struct fol_param_doc {
    const char *section, *key;
    const char *type;       /* "number", "integer", "list", "vector", "choice", "bool", ... */
    const char *unit;       /* unit in scene files ("" when dimensionless) */
    const char *def;        /* default as written in a scene file ("" when required) */
    char range[256];        /* allowed values, human readable */
    const char *doc;        /* one line of documentation */
} fol_param_doc;

FOL_API size_t fol_scene_param_count(void);
/* Fill *out with the documentation of parameter i; returns 0, or -1 if i is too large. */
FOL_API int fol_scene_param_doc(size_t i, fol_param_doc *out);

/* Value of parameter i of p, formatted as it would be written in a scene file. */
FOL_API void fol_scene_format_value(const fol_params *p, size_t i, char *buf, size_t len);

/* The whole resolved scene (every parameter, defaults included) as INI text. */
FOL_API char *fol_scene_resolved_text(const fol_scene *sc);

/* FOL_OK when a run checkpointed under scene `saved` may go on under scene `now`:
 * every parameter equal except the stopping rules (cells.stop_cells, stop_factor,
 * max_steps) and output.checkpoint_minutes.  Else FOL_EINPUT naming the first
 * parameter that differs, with both values.  Not thread-safe (static buffers). */
FOL_API int fol_scene_check_resume(const fol_scene *saved, const fol_scene *now, fol_error *err);

/* Accuracy presets: knob i's values under draft, paper and reference. */
FOL_API size_t fol_scene_preset_count(void);
FOL_API int fol_scene_preset(size_t i, const char **section, const char **key, const char *values[3]);

/* The scene reference as a Markdown table (what the README embeds). */
FOL_API void fol_scene_write_reference(FILE *f);

/* "cells,fit" style name of a stage set. */
FOL_API void fol_stages_format(int stages, char *buf, size_t len);

#endif
