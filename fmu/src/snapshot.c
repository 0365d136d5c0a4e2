/* FMU state snapshots and their serialised form (see snapshot.h for the layout). */
#include "snapshot.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

struct Snapshot {
    ModelData model;
    double time;
    Mode mode;
};

#define MAGIC "TSILSNAP"
#define MAGIC_SIZE 8
#define FORMAT_VERSION 3u /* 2: beta_max added, mode stored; 3: drift_x, drift_y added */
#define BYTE_ORDER_MARK 0x01020304u
#define HEADER_SIZE (MAGIC_SIZE + 4 * sizeof(uint32_t))
#define BODY_SIZE ((1 + N_REALS) * sizeof(double))
#define HASH_SIZE sizeof(uint64_t)
#define SERIALIZED_SIZE (HEADER_SIZE + BODY_SIZE + HASH_SIZE)

static uint64_t fnv1a(const unsigned char *bytes, size_t n) {
    uint64_t hash = 14695981039346656037ull;
    for (size_t i = 0; i < n; i++) {
        hash ^= bytes[i];
        hash *= 1099511628211ull;
    }
    return hash;
}

/* Copies `from` into *state, allocating a snapshot when *state is NULL (FMI: reuse a given one). */
static Status store(Instance *inst, const char *function, const Snapshot *from, Snapshot **state) {
    Snapshot *target = *state ? *state : malloc(sizeof(Snapshot));
    if (!target) return instance_error(inst, "%s: out of memory", function);
    *target = *from;
    *state = target;
    return STATUS_OK;
}

Status snapshot_get(Instance *inst, const char *function, Snapshot **state) {
    if (!instance_allowed(inst, function, MODES_ANY)) return STATUS_ERROR;
    if (!state) return instance_error(inst, "%s: null state pointer", function);
    const Snapshot now = {inst->model, inst->time, inst->mode};
    return store(inst, function, &now, state);
}

static int mode_fits(const Instance *inst, Mode mode) {
    const int common = MODE_INSTANTIATED | MODE_INITIALIZATION | MODE_TERMINATED;
    const int own = inst->is_model_exchange ? (MODE_EVENT | MODE_CONTINUOUS) : MODE_STEP;
    return (mode & (common | own)) && !(mode & (mode - 1)); /* exactly one known bit */
}

/* The checks every restored state passes: the same as ExitInitializationMode, and a mode this
 * interface has. Returns NULL if the state is usable, else why not. */
static const char *unusable(const Instance *inst, const Snapshot *state, char *msg, size_t size) {
    if (!mode_fits(inst, state->mode))
        return "saved in a life-cycle mode this interface does not have (Model Exchange vs "
               "Co-Simulation)";
    if (!model_check_parameters(&state->model, msg, size)) return msg;
    return NULL;
}

Status snapshot_set(Instance *inst, const char *function, const Snapshot *state) {
    if (!instance_allowed(inst, function, MODES_ANY)) return STATUS_ERROR;
    if (!state) return instance_error(inst, "%s: null state", function);
    char msg[256];
    const char *problem = unusable(inst, state, msg, sizeof(msg));
    if (problem)
        return instance_error(inst, "%s: invalid state: %s; state unchanged", function, problem);
    inst->model = state->model;
    inst->time = state->time;
    inst->mode = state->mode;
    return STATUS_OK;
}

Status snapshot_free(Instance *inst, const char *function, Snapshot **state) {
    if (!instance_allowed(inst, function, MODES_ANY)) return STATUS_ERROR;
    if (!state) return instance_error(inst, "%s: null state pointer", function);
    free(*state);
    *state = NULL;
    return STATUS_OK;
}

Status snapshot_size(Instance *inst, const char *function, const Snapshot *state, size_t *size) {
    if (!instance_allowed(inst, function, MODES_ANY)) return STATUS_ERROR;
    if (!state || !size) return instance_error(inst, "%s: null argument", function);
    *size = SERIALIZED_SIZE;
    return STATUS_OK;
}

static void put_u32(unsigned char **at, uint32_t value) {
    memcpy(*at, &value, sizeof(value));
    *at += sizeof(value);
}

static uint32_t get_u32(const unsigned char **at) {
    uint32_t value;
    memcpy(&value, *at, sizeof(value));
    *at += sizeof(value);
    return value;
}

Status snapshot_serialize(Instance *inst, const char *function, const Snapshot *state,
                          unsigned char *out, size_t size) {
    if (!instance_allowed(inst, function, MODES_ANY)) return STATUS_ERROR;
    if (!state || !out) return instance_error(inst, "%s: null state or buffer", function);
    if (size < SERIALIZED_SIZE)
        return instance_error(inst, "%s: buffer of %zu bytes, %zu needed", function, size,
                              SERIALIZED_SIZE);
    unsigned char *at = out;
    memcpy(at, MAGIC, MAGIC_SIZE);
    at += MAGIC_SIZE;
    put_u32(&at, FORMAT_VERSION);
    put_u32(&at, BYTE_ORDER_MARK);
    put_u32(&at, (uint32_t)N_REALS);
    put_u32(&at, (uint32_t)state->mode);
    memcpy(at, &state->time, sizeof(double));
    memcpy(at + sizeof(double), state->model.r, N_REALS * sizeof(double));
    at += BODY_SIZE;
    const uint64_t hash = fnv1a(out, (size_t)(at - out));
    memcpy(at, &hash, sizeof(hash));
    return STATUS_OK;
}

/* Returns NULL when the bytes are a snapshot of this model, else what is wrong with them. */
static const char *check_serialized(const unsigned char *in, size_t size) {
    if (size != SERIALIZED_SIZE) return "wrong size for a snapshot of this model";
    if (memcmp(in, MAGIC, MAGIC_SIZE) != 0) return "not a tractor-sil FMU state (bad magic)";
    const unsigned char *at = in + MAGIC_SIZE;
    if (get_u32(&at) != FORMAT_VERSION) return "unknown snapshot format version";
    if (get_u32(&at) != BYTE_ORDER_MARK) return "written on a platform of other byte order";
    if (get_u32(&at) != (uint32_t)N_REALS) return "written by a model with other variables";
    uint64_t hash;
    memcpy(&hash, in + HEADER_SIZE + BODY_SIZE, sizeof(hash));
    if (hash != fnv1a(in, HEADER_SIZE + BODY_SIZE)) return "corrupt (hash mismatch)";
    return NULL;
}

Status snapshot_deserialize(Instance *inst, const char *function, const unsigned char *in,
                            size_t size, Snapshot **state) {
    if (!instance_allowed(inst, function, MODES_ANY)) return STATUS_ERROR;
    if (!in || !state) return instance_error(inst, "%s: null buffer or state pointer", function);
    const char *problem = check_serialized(in, size);
    if (problem) return instance_error(inst, "%s: %s (%zu bytes), state unchanged", function,
                                       problem, size);
    Snapshot snap;
    const unsigned char *mode_at = in + HEADER_SIZE - sizeof(uint32_t);
    snap.mode = (Mode)get_u32(&mode_at);
    memcpy(&snap.time, in + HEADER_SIZE, sizeof(double));
    memcpy(snap.model.r, in + HEADER_SIZE + sizeof(double), N_REALS * sizeof(double));
    if (!isfinite(snap.time)) return instance_error(inst, "%s: time is not finite", function);
    for (int i = 0; i < N_REALS; i++) {
        if (!isfinite(snap.model.r[i]))
            return instance_error(inst, "%s: %s is not finite, state unchanged", function,
                                  VARIABLES[i].name);
    }
    char msg[256];
    const char *unfit = unusable(inst, &snap, msg, sizeof(msg));
    if (unfit) return instance_error(inst, "%s: invalid state: %s; state unchanged", function, unfit);
    return store(inst, function, &snap, state);
}
