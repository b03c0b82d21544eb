/* The motor FMU's model: hilsim's plant bank behind FMI's life cycle,
 * independent of the FMI version. hs_fmu3.c and hs_fmu2.c are thin
 * adapters over it; both are in the one shared object an exported FMU
 * carries (binaries/<platform>/hilsim_motor.so).
 *
 * Life cycle (FMI 3 names; FMI 2 has the same modes):
 *   instantiated    parameters and the structural solver may be set
 *   initialization  parameters and inputs may be set; outputs read
 *   step            inputs (and Vbat_V) may be set, outputs read, doStep
 *   terminated      only reads
 * A fixed parameter set after initialization, a structural one set after
 * instantiation, an output set at all, are refused with a logged message.
 *
 * Time is t0 + steps*dt, never a running sum; a doStep's communication
 * point must name that instant to within half a step (an importer that
 * sums its steps drifts by rounding). A communication step h must
 * be a whole multiple n of dt (to 1e-9 relative); the model then takes n
 * plant steps. Any other h is refused with a logged message.
 *
 * The start values come from resources/hilsim-motor.txt, written by
 * `hilsim fmu` from the same variable table as the modelDescription. */
#ifndef HS_FMU_MODEL_H
#define HS_FMU_MODEL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define HS_FMU_START_FILE "hilsim-motor.txt"
#define HS_FMU_MODEL_ID   "hilsim_motor"

typedef enum {
	HS_FMU_INSTANTIATED,
	HS_FMU_INIT,
	HS_FMU_STEP,
	HS_FMU_TERMINATED,
} hs_fmu_mode;

/* The FMI logger behind the adapter: error false for information. */
typedef void (*hs_fmu_log_fn)(void *env, bool error, const char *msg);

typedef struct hs_fmu_model hs_fmu_model;

/* Reads resource_dir/hilsim-motor.txt; refuses a token that is not the
 * file's (the modelDescription's instantiationToken / guid). NULL on
 * error, logged. */
hs_fmu_model *hs_fmu_model_new(const char *resource_dir, const char *token, hs_fmu_log_fn log,
			       void *env);
void hs_fmu_model_free(hs_fmu_model *m);
hs_fmu_mode hs_fmu_model_mode(const hs_fmu_model *m);
/* Back to instantiated, the start values restored. */
void hs_fmu_model_reset(hs_fmu_model *m);

/* 0 ok, -1 refused (logged). n values for n value references. int64 is
 * the carrier of every integer type, bool of Booleans. */
int hs_fmu_model_set_f64(hs_fmu_model *m, const uint32_t *vr, size_t n, const double *v);
int hs_fmu_model_set_int(hs_fmu_model *m, const uint32_t *vr, size_t n, const int64_t *v);
int hs_fmu_model_set_bool(hs_fmu_model *m, const uint32_t *vr, size_t n, const bool *v);
int hs_fmu_model_get_f64(hs_fmu_model *m, const uint32_t *vr, size_t n, double *v);
int hs_fmu_model_get_int(hs_fmu_model *m, const uint32_t *vr, size_t n, int64_t *v);
int hs_fmu_model_get_bool(hs_fmu_model *m, const uint32_t *vr, size_t n, bool *v);

int hs_fmu_model_enter_init(hs_fmu_model *m, double t0);
int hs_fmu_model_exit_init(hs_fmu_model *m);
int hs_fmu_model_do_step(hs_fmu_model *m, double t, double h);
int hs_fmu_model_terminate(hs_fmu_model *m);

/* An FMU state: a flat byte image of the model, so get, set and serialize
 * are copies. get fills reuse when it fits (else a new one); NULL on no
 * memory (logged). set, serialize and deserialize refuse (logged) a state
 * of another model's size or kind. */
typedef struct hs_fmu_state hs_fmu_state;
hs_fmu_state *hs_fmu_state_get(hs_fmu_model *m, hs_fmu_state *reuse);
int hs_fmu_state_set(hs_fmu_model *m, const hs_fmu_state *s);
void hs_fmu_state_free(hs_fmu_state *s);
size_t hs_fmu_state_size(const hs_fmu_state *s);
int hs_fmu_state_serialize(hs_fmu_model *m, const hs_fmu_state *s, void *out, size_t cap);
hs_fmu_state *hs_fmu_state_deserialize(hs_fmu_model *m, const void *in, size_t size);

#endif
