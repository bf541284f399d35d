/* FMI 2.0 co-simulation glue of the khv-ptes C FMUs: hand-written, the same for every model.
 * A thin layer over the shared state machine (ptes_core.h): the FMI 2.0 signatures (from the
 * official headers, fmi2Functions.h), the FMI 2.0 value references (one per scalar) and the
 * FMI 2.0-only calls (fmi2SetupExperiment, fmi2Get*Status). */
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "ptes_core.h"

typedef struct {
    PtesInstance core;                  /* first: a PtesInstance * is a Fmi2Instance * */
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
} Fmi2Instance;

static const PtesApi API = {"fmi2", "Real", "2.0", 0};

#define INSTANCE(comp) PtesInstance *c = (PtesInstance *)(comp); if (!c) return fmi2Error

static void send_log(PtesInstance *c, PtesStatus st, const char *category, const char *message)
{
    const Fmi2Instance *g = (const Fmi2Instance *)c;
    if (g->logger) g->logger(g->env, c->name, (fmi2Status)st, category, "%s", message);
}

/* an unknown value reference, or one of the other type */
static PtesStatus var(PtesInstance *c, fmi2ValueReference vr, int string)
{
    if (vr >= (fmi2ValueReference)PTES_NVR) return ptes_unknown_vr(c, vr, PTES_NVR);
    if (ptes_var_string[vr] != string) return ptes_wrong_type(c, ptes_var_name[vr], vr, string);
    return PTES_OK;
}

/* --- life cycle ------------------------------------------------------------------------ */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging)
{
    Fmi2Instance *g;
    (void)resources; (void)visible;
    if (!cb || type != fmi2CoSimulation || !guid || strcmp(guid, PTES_INSTANTIATION_TOKEN) != 0) {
        if (cb && cb->logger)
            cb->logger(cb->componentEnvironment, name ? name : "?", fmi2Error, "logStatusError", "%s",
                       type != fmi2CoSimulation ? "this FMU supports co-simulation only"
                       : "fmi2Instantiate: the GUID does not match this FMU's model description");
        return NULL;
    }
    g = (Fmi2Instance *)calloc(1, sizeof *g);
    if (!g) return NULL;
    g->logger = cb->logger;
    g->env = cb->componentEnvironment;
    ptes_init(&g->core, name, logging, &API, send_log);
    return g;
}

void fmi2FreeInstance(fmi2Component comp)
{
    if (!comp) return;
    ptes_release((PtesInstance *)comp);
    free(comp);
}

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean on, size_t n, const fmi2String cats[])
{
    INSTANCE(comp);
    (void)n; (void)cats;
    c->logging = on != 0;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean tol_defined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stop_defined, fmi2Real stop)
{
    INSTANCE(comp);
    (void)tol_defined; (void)tol;
    if (ptes_expect(c, "fmi2SetupExperiment", PTES_INSTANTIATED) || ptes_set_start_time(c, start, "fmi2SetupExperiment"))
        return fmi2Error;
    return (fmi2Status)ptes_set_stop_time(c, stop_defined, stop, "fmi2SetupExperiment");
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp)
{
    INSTANCE(comp);
    return (fmi2Status)ptes_enter_init(c, "fmi2EnterInitializationMode");
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp)
{
    INSTANCE(comp);
    return (fmi2Status)ptes_exit_init(c, "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component comp)
{
    INSTANCE(comp);
    return (fmi2Status)ptes_terminate(c, "fmi2Terminate");
}

fmi2Status fmi2Reset(fmi2Component comp)
{
    INSTANCE(comp);
    ptes_reset(c);
    return fmi2OK;
}

/* --- values ---------------------------------------------------------------------------- */
fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Real value[])
{
    size_t i;
    INSTANCE(comp);
    if (n == 0) return fmi2OK;
    if (ptes_get_begin(c, "fmi2GetReal")) return fmi2Error;
    for (i = 0; i < n; i++)
        if (var(c, vr[i], 0) || ptes_get_check(c, (int)vr[i], "fmi2GetReal")) return fmi2Error;
    ptes_get_ready(c);
    for (i = 0; i < n; i++) value[i] = ptes_get_real(c, (int)vr[i]);
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Real value[])
{
    size_t i;
    PtesStatus st;
    INSTANCE(comp);
    for (i = 0; i < n; i++)
        if ((st = var(c, vr[i], 0)) || (st = ptes_set_real_check(c, (int)vr[i], value[i]))) return (fmi2Status)st;
    for (i = 0; i < n; i++) ptes_set_real(c, (int)vr[i], value[i]);
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2String value[])
{
    size_t i;
    INSTANCE(comp);
    if (n == 0) return fmi2OK;
    if (ptes_get_begin(c, "fmi2GetString")) return fmi2Error;
    for (i = 0; i < n; i++) if (var(c, vr[i], 1)) return fmi2Error;
    for (i = 0; i < n; i++) value[i] = ptes_get_string(c, (int)vr[i]);
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2String value[])
{
    size_t i;
    INSTANCE(comp);
    for (i = 0; i < n; i++)
        if (var(c, vr[i], 1) || ptes_set_string_check(c, (int)vr[i], value[i])) return fmi2Error;
    for (i = 0; i < n; i++) ptes_set_string(c, (int)vr[i], value[i]);
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Integer v[])
{ INSTANCE(comp); (void)v; return (fmi2Status)ptes_no_such(c, "Integer", vr, n); }
fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[])
{ INSTANCE(comp); (void)v; return (fmi2Status)ptes_no_such(c, "Integer", vr, n); }
fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[])
{ INSTANCE(comp); (void)v; return (fmi2Status)ptes_no_such(c, "Boolean", vr, n); }
fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[])
{ INSTANCE(comp); (void)v; return (fmi2Status)ptes_no_such(c, "Boolean", vr, n); }

/* --- the communication step -------------------------------------------------------------- */
fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h, fmi2Boolean no_prior)
{
    double reached;
    INSTANCE(comp);
    (void)no_prior;
    return (fmi2Status)ptes_do_step(c, t, h, &reached);
}

fmi2Status fmi2CancelStep(fmi2Component comp)
{
    INSTANCE(comp);
    return (fmi2Status)ptes_unsupported(c, "fmi2CancelStep (every doStep completes synchronously)");
}

static fmi2Status status_query(PtesInstance *c, fmi2StatusKind s)
{
    return (fmi2Status)ptes_refuse(c, "fmi2Get*Status(%d): this FMU completes every doStep synchronously (no "
                                   "pending status)", (int)s);
}
fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Status *v)
{ INSTANCE(comp); (void)v; return status_query(c, s); }
fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Real *v)
{
    INSTANCE(comp);
    if (s == fmi2LastSuccessfulTime && c->s.have_sim && v) { *v = c->F[PTES_F_NOW]; return fmi2OK; }
    return status_query(c, s);
}
fmi2Status fmi2GetIntegerStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Integer *v)
{ INSTANCE(comp); (void)v; return status_query(c, s); }
fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Boolean *v)
{
    INSTANCE(comp);
    if (s == fmi2Terminated && v) { *v = fmi2False; return fmi2OK; }
    return status_query(c, s);
}
fmi2Status fmi2GetStringStatus(fmi2Component comp, const fmi2StatusKind s, fmi2String *v)
{ INSTANCE(comp); (void)v; return status_query(c, s); }

fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[])
{ INSTANCE(comp); (void)vr; (void)n; (void)order; (void)value; return (fmi2Status)ptes_unsupported(c, "fmi2SetRealInputDerivatives"); }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[])
{ INSTANCE(comp); (void)vr; (void)n; (void)order; (void)value; return (fmi2Status)ptes_unsupported(c, "fmi2GetRealOutputDerivatives"); }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real du[], fmi2Real dz[])
{
    INSTANCE(comp);
    (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz;
    return (fmi2Status)ptes_unsupported(c, "fmi2GetDirectionalDerivative");
}

/* --- FMU states ------------------------------------------------------------------------- */
fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *state)
{ INSTANCE(comp); return (fmi2Status)ptes_state_get(c, state, "fmi2GetFMUstate"); }
fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate state)
{ INSTANCE(comp); return (fmi2Status)ptes_state_set(c, state, "fmi2SetFMUstate"); }
fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *state)
{ (void)comp; ptes_state_free(state); return fmi2OK; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate state, size_t *size)
{ INSTANCE(comp); return (fmi2Status)ptes_state_size(c, state, size, "fmi2SerializedFMUstateSize"); }
fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate state, fmi2Byte bytes[], size_t size)
{ INSTANCE(comp); return (fmi2Status)ptes_state_serialize(c, state, (unsigned char *)bytes, size, "fmi2SerializeFMUstate"); }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state)
{
    INSTANCE(comp);
    return (fmi2Status)ptes_state_deserialize(c, (const unsigned char *)bytes, size, state, "fmi2DeSerializeFMUstate");
}
