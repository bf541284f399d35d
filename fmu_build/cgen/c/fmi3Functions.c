/* FMI 3.0 co-simulation glue of the khv-ptes C FMUs: hand-written, the same for every model.
 * A thin layer over the shared state machine (ptes_core.h): the FMI 3.0 signatures (from the
 * official headers, fmi3Functions.h) and the FMI 3.0 value references, where value reference 0
 * is the independent variable time and an n-D variable is one array (ptes_var3_first/count:
 * its scalars, row-major). Every function of the FMI 3.0 API is exported; what a co-simulation
 * FMU without event mode does not do is in fmi3Unsupported.c. */
#include <stdlib.h>
#include <string.h>

/* the official header declares the preemption callbacks without (void), which clang rejects
 * under -pedantic -Werror (zig cc; an explicit void is proposed in fmi-standard PR 1899) */
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wstrict-prototypes"
#include "fmi3Functions.h"
#pragma GCC diagnostic pop
#include "ptes_core.h"

typedef struct {
    PtesInstance core;                  /* first: a PtesInstance * is a Fmi3Instance * */
    fmi3LogMessageCallback logger;
    fmi3InstanceEnvironment env;
} Fmi3Instance;

static const PtesApi API = {"fmi3", "Float64", "3.0", 1};

#define INSTANCE(inst) PtesInstance *c = (PtesInstance *)(inst); if (!c) return fmi3Error

static void send_log(PtesInstance *c, PtesStatus st, const char *category, const char *message)
{
    const Fmi3Instance *g = (const Fmi3Instance *)c;
    if (g->logger) g->logger(g->env, (fmi3Status)st, category, message);
}

/* an unknown value reference, or one of the other type */
static inline PtesStatus var(PtesInstance *c, fmi3ValueReference vr, int string)
{
    if (vr >= (fmi3ValueReference)PTES_NVAR3) return ptes_unknown_vr(c, vr, PTES_NVAR3);
    if ((vr == 0 ? 0 : ptes_var_string[ptes_var3_first[vr]]) != string)
        return ptes_wrong_type(c, ptes_var3_name[vr], vr, string);
    return PTES_OK;
}

static PtesStatus no_arrays(PtesInstance *c, const char *call, const void *vr, const void *values, size_t nvalues)
{
    if (!vr || (nvalues > 0 && !values)) return ptes_refuse(c, "%s: no value references or values given (NULL)", call);
    return PTES_OK;
}

static PtesStatus count_mismatch(PtesInstance *c, const char *call, size_t n, size_t nvalues)
{
    return ptes_refuse(c, "%s: the value references have %llu values but nValues = %llu", call,
                       (unsigned long long)n, (unsigned long long)nvalues);
}

/* the number of values of the value references (each known and of the type) */
static PtesStatus count(PtesInstance *c, const char *call, const fmi3ValueReference vr[], size_t nvr, int string,
                        size_t nvalues)
{
    size_t i, n = 0;
    for (i = 0; i < nvr; i++) {
        if (var(c, vr[i], string)) return PTES_ERROR;
        n += (size_t)ptes_var3_count[vr[i]];
    }
    return n == nvalues ? PTES_OK : count_mismatch(c, call, n, nvalues);
}

static double now(const PtesInstance *c) { return c->s.have_sim ? c->F[PTES_F_NOW] : c->s.t_start; }

/* --- life cycle ------------------------------------------------------------------------ */
const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance inst, fmi3Boolean on, size_t n, const fmi3String cats[])
{
    INSTANCE(inst);
    (void)n; (void)cats;
    c->logging = on != 0;
    return fmi3OK;
}

static void tell(fmi3LogMessageCallback log, fmi3InstanceEnvironment env, const char *message)
{
    if (log) log(env, fmi3Error, "logStatusError", message);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
                                         fmi3Boolean logging, fmi3Boolean event_mode, fmi3Boolean early_return,
                                         const fmi3ValueReference required[], size_t n_required,
                                         fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                                         fmi3IntermediateUpdateCallback update)
{
    Fmi3Instance *g;
    (void)resources; (void)visible; (void)early_return; (void)required; (void)n_required; (void)update;
    if (!token || strcmp(token, PTES_INSTANTIATION_TOKEN) != 0) {
        tell(log, env, "fmi3InstantiateCoSimulation: the instantiation token does not match this FMU's model "
             "description");
        return NULL;
    }
    if (event_mode) {
        tell(log, env, "fmi3InstantiateCoSimulation: eventModeUsed = true, but this FMU has no event mode "
             "(hasEventMode = false)");
        return NULL;
    }
    g = (Fmi3Instance *)calloc(1, sizeof *g);
    if (!g) return NULL;
    g->logger = log;
    g->env = env;
    ptes_init(&g->core, name, logging, &API, send_log);
    return g;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
                                          fmi3Boolean logging, fmi3InstanceEnvironment env, fmi3LogMessageCallback log)
{
    (void)name; (void)token; (void)resources; (void)visible; (void)logging;
    tell(log, env, "fmi3InstantiateModelExchange: this FMU supports co-simulation only");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String name, fmi3String token, fmi3String resources,
                                               fmi3Boolean visible, fmi3Boolean logging, fmi3InstanceEnvironment env,
                                               fmi3LogMessageCallback log, fmi3ClockUpdateCallback clock,
                                               fmi3LockPreemptionCallback lock, fmi3UnlockPreemptionCallback unlock)
{
    (void)name; (void)token; (void)resources; (void)visible; (void)logging; (void)clock; (void)lock; (void)unlock;
    tell(log, env, "fmi3InstantiateScheduledExecution: this FMU supports co-simulation only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance inst)
{
    if (!inst) return;
    ptes_release((PtesInstance *)inst);
    free(inst);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance inst, fmi3Boolean tol_defined, fmi3Float64 tol, fmi3Float64 start,
                                       fmi3Boolean stop_defined, fmi3Float64 stop)
{
    const char *call = "fmi3EnterInitializationMode";
    INSTANCE(inst);
    (void)tol_defined; (void)tol;
    if (ptes_expect(c, call, PTES_INSTANTIATED) || ptes_set_start_time(c, start, call)
        || ptes_set_stop_time(c, stop_defined, stop, call)) return fmi3Error;
    return (fmi3Status)ptes_enter_init(c, call);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance inst)
{
    INSTANCE(inst);
    return (fmi3Status)ptes_exit_init(c, "fmi3ExitInitializationMode");
}

fmi3Status fmi3Terminate(fmi3Instance inst)
{
    INSTANCE(inst);
    return (fmi3Status)ptes_terminate(c, "fmi3Terminate");
}

fmi3Status fmi3Reset(fmi3Instance inst)
{
    INSTANCE(inst);
    ptes_reset(c);
    return fmi3OK;
}

/* --- values ---------------------------------------------------------------------------- */
static fmi3Status get_checked(PtesInstance *c, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 values[],
                              size_t nvalues)
{
    const char *call = "fmi3GetFloat64";
    size_t i, n = 0;
    int j;
    if (no_arrays(c, call, vr, values, nvalues) || ptes_get_begin(c, call)) return fmi3Error;
    ptes_get_ready(c);
    for (i = 0; i < nvr; i++) {                 /* check and read each value (within nValues) */
        if (var(c, vr[i], 0)) return fmi3Error;
        if (n + (size_t)ptes_var3_count[vr[i]] > nvalues) return (fmi3Status)count(c, call, vr, nvr, 0, nvalues);
        if (vr[i] == 0) { values[n++] = now(c); continue; }
        for (j = 0; j < ptes_var3_count[vr[i]]; j++) {
            if (ptes_get_check(c, ptes_var3_first[vr[i]] + j, call)) return fmi3Error;
            values[n++] = ptes_get_real(c, ptes_var3_first[vr[i]] + j);
        }
    }
    return n == nvalues ? fmi3OK : (fmi3Status)count_mismatch(c, call, n, nvalues);
}

/* the path of every communication step: known Float64 variables other than time, nValues of them
 * (anything else goes the checked way, which says what is wrong) */
#define PLAIN(r, k, cnt, n) ((r) == 0 || (r) >= (fmi3ValueReference)PTES_NVAR3 ? 0 \
    : ((k) = ptes_var3_first[(r)], (cnt) = ptes_var3_count[(r)], !ptes_var_string[(k)] && (n) + (size_t)(cnt) <= nvalues))

fmi3Status fmi3GetFloat64(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 values[],
                          size_t nvalues)
{
    size_t i, n = 0;
    int j, k = 0, cnt = 0;
    INSTANCE(inst);
    if (nvr == 0) return fmi3OK;
    if (c->s.phase < PTES_STEPPING || !vr || !values) return get_checked(c, vr, nvr, values, nvalues);
    ptes_get_ready(c);
    for (i = 0; i < nvr; i++) {
        if (!PLAIN(vr[i], k, cnt, n)) return get_checked(c, vr, nvr, values, nvalues);
        for (j = 0; j < cnt; j++) values[n++] = ptes_get_real(c, k + j);
    }
    return n == nvalues ? fmi3OK : get_checked(c, vr, nvr, values, nvalues);
}

fmi3Status fmi3SetFloat64(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 values[],
                          size_t nvalues)
{
    const char *call = "fmi3SetFloat64";
    size_t i, n = 0;
    int j, k = 0, cnt = 0;
    PtesStatus st;
    INSTANCE(inst);
    if (nvr == 0) return fmi3OK;
    if (nvr == 1 && nvalues == 1 && vr && values && PLAIN(vr[0], k, cnt, n)) {    /* one scalar: an input */
        if ((st = ptes_set_real_check(c, k, values[0]))) return (fmi3Status)st;
        ptes_set_real(c, k, values[0]);
        return fmi3OK;
    }
    for (i = 0; vr && values && i < nvr; i++) {     /* check every value first */
        if (!PLAIN(vr[i], k, cnt, n)) break;
        for (j = 0; j < cnt; j++)
            if ((st = ptes_set_real_check(c, k + j, values[n++]))) return (fmi3Status)st;
    }
    if (!vr || !values || i < nvr || n != nvalues) {
        if (no_arrays(c, call, vr, values, nvalues) || count(c, call, vr, nvr, 0, nvalues)) return fmi3Error;
        return (fmi3Status)ptes_refuse(c, "time (value reference 0) is the independent variable: it cannot be "
                                       "set (fmi3DoStep advances it)");
    }
    for (i = 0, n = 0; i < nvr; i++)
        for (j = 0; j < ptes_var3_count[vr[i]]; j++) ptes_set_real(c, ptes_var3_first[vr[i]] + j, values[n++]);
    return fmi3OK;
}

fmi3Status fmi3GetString(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr, fmi3String values[],
                         size_t nvalues)
{
    const char *call = "fmi3GetString";
    size_t i, n = 0;
    int j;
    INSTANCE(inst);
    if (nvr == 0) return fmi3OK;
    if (no_arrays(c, call, vr, values, nvalues) || ptes_get_begin(c, call) || count(c, call, vr, nvr, 1, nvalues))
        return fmi3Error;
    for (i = 0; i < nvr; i++)
        for (j = 0; j < ptes_var3_count[vr[i]]; j++) values[n++] = ptes_get_string(c, ptes_var3_first[vr[i]] + j);
    return fmi3OK;
}

fmi3Status fmi3SetString(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr, const fmi3String values[],
                         size_t nvalues)
{
    const char *call = "fmi3SetString";
    size_t i, n = 0;
    int j;
    INSTANCE(inst);
    if (nvr == 0) return fmi3OK;
    if (no_arrays(c, call, vr, values, nvalues) || count(c, call, vr, nvr, 1, nvalues)) return fmi3Error;
    for (i = 0; i < nvr; i++)
        for (j = 0; j < ptes_var3_count[vr[i]]; j++)
            if (ptes_set_string_check(c, ptes_var3_first[vr[i]] + j, values[n++])) return fmi3Error;
    for (i = 0, n = 0; i < nvr; i++)
        for (j = 0; j < ptes_var3_count[vr[i]]; j++) ptes_set_string(c, ptes_var3_first[vr[i]] + j, values[n++]);
    return fmi3OK;
}

/* --- the communication step -------------------------------------------------------------- */
fmi3Status fmi3DoStep(fmi3Instance inst, fmi3Float64 t, fmi3Float64 h, fmi3Boolean no_prior, fmi3Boolean *event,
                      fmi3Boolean *terminate, fmi3Boolean *early_return, fmi3Float64 *last_time)
{
    double reached;
    PtesStatus st;
    INSTANCE(inst);
    (void)no_prior;
    st = ptes_do_step(c, t, h, &reached);
    if (event) *event = fmi3False;
    if (terminate) *terminate = fmi3False;
    if (early_return) *early_return = fmi3False;
    if (last_time) *last_time = reached;
    return (fmi3Status)st;
}

/* --- FMU states ------------------------------------------------------------------------- */
fmi3Status fmi3GetFMUState(fmi3Instance inst, fmi3FMUState *state)
{ INSTANCE(inst); return (fmi3Status)ptes_state_get(c, state, "fmi3GetFMUState"); }
fmi3Status fmi3SetFMUState(fmi3Instance inst, fmi3FMUState state)
{ INSTANCE(inst); return (fmi3Status)ptes_state_set(c, state, "fmi3SetFMUState"); }
fmi3Status fmi3FreeFMUState(fmi3Instance inst, fmi3FMUState *state)
{ (void)inst; ptes_state_free(state); return fmi3OK; }
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance inst, fmi3FMUState state, size_t *size)
{ INSTANCE(inst); return (fmi3Status)ptes_state_size(c, state, size, "fmi3SerializedFMUStateSize"); }
fmi3Status fmi3SerializeFMUState(fmi3Instance inst, fmi3FMUState state, fmi3Byte bytes[], size_t size)
{ INSTANCE(inst); return (fmi3Status)ptes_state_serialize(c, state, bytes, size, "fmi3SerializeFMUState"); }
fmi3Status fmi3DeserializeFMUState(fmi3Instance inst, const fmi3Byte bytes[], size_t size, fmi3FMUState *state)
{ INSTANCE(inst); return (fmi3Status)ptes_state_deserialize(c, bytes, size, state, "fmi3DeserializeFMUState"); }
