/* The shared state machine of the khv-ptes C FMUs: hand-written, the same for every model and
 * for both FMI versions. fmi2Functions.c and fmi3Functions.c are thin layers over it; the model
 * unit (generated) provides what ptes_model.h declares.
 *
 * An instance lives in one of four phases (instantiated, initialization, stepping, terminated).
 * Every function here answers with a PtesStatus whose numbers are those of fmi2Status and
 * fmi3Status, and logs through the glue's logger with that same status: PTES_ERROR for a call
 * the standard forbids or an illegal argument (a step past the stop time or longer than
 * PTES_MAX_STEPS internal steps included), PTES_DISCARD (nothing changed, or a diverged step
 * stopped where it diverged; the computation may go on) for a value or a step the model cannot
 * take, PTES_WARNING (once) for a communication step longer than the model's comm_checks allow.
 * Needs only libc and libm.
 */
#ifndef PTES_CORE_H
#define PTES_CORE_H

#include <math.h>
#include <stddef.h>
#include <stdint.h>

#include "ptes_model.h"

#if defined(__GNUC__) && !defined(_WIN32)
#pragma GCC visibility push(hidden)
#endif

typedef enum { PTES_OK, PTES_WARNING, PTES_DISCARD, PTES_ERROR, PTES_FATAL } PtesStatus;
enum { PTES_INSTANTIATED, PTES_INITIALIZATION, PTES_STEPPING, PTES_TERMINATED };

#define PTES_STR_LEN 64                 /* a settable String parameter keeps up to 63 bytes */
#define PTES_MAX_STEPS 1e8              /* internal steps (of dt) one doStep may take: a longer step is an error */
#define PTES_NCHOICE_ALLOC (PTES_NCHOICE > 0 ? PTES_NCHOICE : 1)

/* What the messages say about the FMI version of the glue. */
typedef struct {
    const char *prefix;                 /* "fmi2" | "fmi3": call names in messages */
    const char *real;                   /* "Real" | "Float64": the Real type's name */
    const char *version;                /* "2.0" | "3.0" */
    int get_before_init;                /* FMI 3.0: start values may be read when instantiated */
} PtesApi;

/* Everything an FMU state saves besides the arrays (fixed size: serialized as bytes). */
typedef struct {
    int64_t phase, have_sim, dirty, nF;
    double t_start, sim_t0, t_stop;
    int64_t stop_defined, warned;       /* a stop time was set; the coarse-step warning was given */
    int32_t sim_choice[PTES_NCHOICE_ALLOC];      /* the choice index of each settable String */
    char str[PTES_NCHOICE_ALLOC][PTES_STR_LEN];  /* their values as set */
    char sim_str[PTES_NCHOICE_ALLOC][PTES_STR_LEN];
} PtesScalars;

typedef struct PtesInstance PtesInstance;
typedef void (*PtesLogger)(PtesInstance *c, PtesStatus status, const char *category, const char *message);

struct PtesInstance {
    PtesLogger logger;                  /* the glue's: calls the master's callback */
    const PtesApi *api;
    char name[128];
    int logging;                        /* loggingOn: also OK and warning messages */
    PtesScalars s;
    double vals[PTES_NVR], u[PTES_NIN], P[PTES_NP], simP[PTES_NP], V[PTES_NV], REC[1];
    int64_t caps[PTES_NDELAY + 1];
    double *F, *C;                      /* allocated at initialization (sizes from the parameters) */
    int64_t *I;
};

/* life cycle */
void ptes_init(PtesInstance *c, const char *name, int logging, const PtesApi *api, PtesLogger logger);
void ptes_release(PtesInstance *c);
void ptes_reset(PtesInstance *c);
PtesStatus ptes_expect(PtesInstance *c, const char *call, int phase);
PtesStatus ptes_set_start_time(PtesInstance *c, double start, const char *call);
PtesStatus ptes_set_stop_time(PtesInstance *c, int defined, double stop, const char *call);
PtesStatus ptes_enter_init(PtesInstance *c, const char *call);
PtesStatus ptes_exit_init(PtesInstance *c, const char *call);
PtesStatus ptes_terminate(PtesInstance *c, const char *call);

/* values, by scalar index k (the FMI 2.0 value reference): check every value of a call, then
 * apply them all (a refused call changes nothing) */
PtesStatus ptes_unknown_vr(PtesInstance *c, uint64_t vr, uint64_t count);
PtesStatus ptes_wrong_type(PtesInstance *c, const char *name, uint64_t vr, int string);
PtesStatus ptes_get_refused(PtesInstance *c, const char *call);
PtesStatus ptes_output_check(PtesInstance *c, int k, const char *call);
void ptes_refresh(PtesInstance *c);
const char *ptes_get_string(const PtesInstance *c, int k);
PtesStatus ptes_set_real_checks(PtesInstance *c, int k, double x);
PtesStatus ptes_set_string_check(PtesInstance *c, int k, const char *x);
void ptes_set_string(PtesInstance *c, int k, const char *x);
PtesStatus ptes_no_such(PtesInstance *c, const char *type, const uint32_t vr[], size_t n);
PtesStatus ptes_unsupported(PtesInstance *c, const char *what);

/* the paths of every communication step, inline: reading a value (an output before stepping mode
 * needs the parameters checked and the arrays built), setting a finite input */
static inline PtesStatus ptes_get_begin(PtesInstance *c, const char *call)
{
    return c->s.phase == PTES_INSTANTIATED && !c->api->get_before_init ? ptes_get_refused(c, call) : PTES_OK;
}

static inline void ptes_get_ready(PtesInstance *c)
{
    if (c->s.dirty) ptes_refresh(c);
}

static inline PtesStatus ptes_get_check(PtesInstance *c, int k, const char *call)
{
    return ptes_var_kind[k] != PTES_OUTPUT || c->s.phase >= PTES_STEPPING ? PTES_OK : ptes_output_check(c, k, call);
}

static inline double ptes_get_real(const PtesInstance *c, int k)
{
    if (ptes_var_kind[k] == PTES_OUTPUT) return c->s.have_sim ? c->F[ptes_var_src[k]] : 0.0;
    return c->vals[k];
}

static inline PtesStatus ptes_set_real_check(PtesInstance *c, int k, double x)
{
    return ptes_var_kind[k] == PTES_INPUT && c->s.phase != PTES_TERMINATED && isfinite(x) ? PTES_OK
           : ptes_set_real_checks(c, k, x);
}

static inline void ptes_set_real(PtesInstance *c, int k, double x)
{
    c->vals[k] = x;
    if (ptes_var_kind[k] != PTES_INPUT) return;
    c->u[ptes_var_src[k]] = x;
    c->s.dirty = PTES_FEEDTHROUGH;
}

/* the communication step; *reached: the time the instance is at afterwards */
PtesStatus ptes_do_step(PtesInstance *c, double t, double h, double *reached);

/* FMU states (ptes_state.c): one blob (header with the instantiation token, scalars, arrays) */
PtesStatus ptes_state_get(PtesInstance *c, void **state, const char *call);
PtesStatus ptes_state_set(PtesInstance *c, const void *state, const char *call);
void ptes_state_free(void **state);
PtesStatus ptes_state_size(PtesInstance *c, const void *state, size_t *size, const char *call);
PtesStatus ptes_state_serialize(PtesInstance *c, const void *state, unsigned char *bytes, size_t size,
                                const char *call);
PtesStatus ptes_state_deserialize(PtesInstance *c, const unsigned char *bytes, size_t size, void **state,
                                  const char *call);

/* messages */
void ptes_log(PtesInstance *c, PtesStatus status, const char *fmt, ...)
#if defined(__GNUC__) && !defined(_WIN32)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
PtesStatus ptes_refuse(PtesInstance *c, const char *fmt, ...)
#if defined(__GNUC__) && !defined(_WIN32)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
const char *ptes_str_repr(const char *s, char *buf, size_t len);

#if defined(__GNUC__) && !defined(_WIN32)
#pragma GCC visibility pop
#endif

#endif
