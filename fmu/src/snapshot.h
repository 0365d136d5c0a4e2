/* FMU state snapshots (FMI get/set/free FMUstate) and their byte form, FMI-version neutral.
 * A snapshot holds everything a rollback needs: every real variable, the FMU time and the
 * life-cycle mode (so a state saved in step mode also restarts an FMI 3 instance that an error
 * terminated). Restoring checks the parameters as ExitInitializationMode does.
 *
 * Serialised form (native byte order; for the platform that wrote it), format version 2:
 *   "TSILSNAP" | u32 format version | u32 byte-order mark 0x01020304 | u32 N_REALS | u32 mode |
 *   f64 time | f64 r[N_REALS] | u64 FNV-1a hash of every byte before it */
#ifndef SNAPSHOT_H
#define SNAPSHOT_H

#include <stddef.h>

#include "instance.h"

typedef struct Snapshot Snapshot;

/* Copies the instance into *state, allocating a snapshot when *state is NULL. */
Status snapshot_get(Instance *inst, const char *function, Snapshot **state);

/* Makes the instance's variables, time and mode those of the snapshot, if its parameters are
 * usable and its mode exists for this interface (Co-Simulation or Model Exchange). */
Status snapshot_set(Instance *inst, const char *function, const Snapshot *state);

/* Frees *state (NULL is allowed) and sets it to NULL. */
Status snapshot_free(Instance *inst, const char *function, Snapshot **state);

/* FMI's SerializedFMUstateSize: the size of every serialised snapshot of this model. */
Status snapshot_size(Instance *inst, const char *function, const Snapshot *state, size_t *size);

Status snapshot_serialize(Instance *inst, const char *function, const Snapshot *state,
                          unsigned char *out, size_t size);

/* Checks size, header, hash and values (finite, usable parameters) before anything is
 * allocated; on any error *state is left as it was. */
Status snapshot_deserialize(Instance *inst, const char *function, const unsigned char *in,
                            size_t size, Snapshot **state);

#endif
