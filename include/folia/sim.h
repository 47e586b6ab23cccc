/* folia: one clone run (the cells stage for one clone, section 2.1).
 *
 * A fol_sim is a value: its own clone, relaxer, random streams and the full history
 * of its steps, so many run at once on OpenMP threads and a run can be checkpointed
 * (serialised to bytes) and resumed bit for bit.
 *
 * One step = a growth substep (eqn 3) + relaxation, then a division substep (eqn 5,
 * all cells with g >= g_max) + relaxation; the paper relaxes after each. */
#ifndef FOLIA_SIM_H
#define FOLIA_SIM_H

#include <stddef.h>

#include "folia/api.h"
#include "folia/clone.h"
#include "folia/error.h"
#include "folia/params.h"
#include "folia/step_record.h"

typedef struct fol_sim fol_sim;

/* A clone for concentration p->cells.kappa[kappa_index], the clone_index-th of its
 * ensemble: its random streams derive from (p->seed, kappa_index, clone_index) only.
 * Builds the initial clone (single cell or block), relaxes it, records marker
 * reference positions. */
FOL_API int fol_sim_create(fol_sim **out, const fol_params *p, int kappa_index, int clone_index,
                           fol_error *err);
FOL_API void fol_sim_destroy(fol_sim *s);

/* Advance one step; appends a record to the history and copies it to *rec if non-NULL. */
FOL_API int fol_sim_step(fol_sim *s, fol_step_record *rec, fol_error *err);

/* 1 when a stopping rule (target count, multiple of the initial count, step cap) holds. */
FOL_API int fol_sim_finished(const fol_sim *s);

FOL_API const fol_clone *fol_sim_clone(const fol_sim *s);
FOL_API double fol_sim_kappa(const fol_sim *s);
FOL_API int fol_sim_kappa_index(const fol_sim *s); /* index into p->cells.kappa */

/* History: records 0..n-1 (record 0 is the initial state, step 0). */
FOL_API size_t fol_sim_history_len(const fol_sim *s);
FOL_API const fol_step_record *fol_sim_history(const fol_sim *s);

/* Checkpoint: the whole state (clone, streams, history, counters) as bytes, with a
 * format version and a hash of the parameters; deserialise refuses a blob from other
 * parameters or version with a message saying why.  *buf is malloc'd, caller frees. */
FOL_API int fol_sim_serialize(const fol_sim *s, void **buf, size_t *len, fol_error *err);
FOL_API int fol_sim_deserialize(fol_sim **out, const fol_params *p, const void *buf, size_t len,
                                fol_error *err);

#endif
