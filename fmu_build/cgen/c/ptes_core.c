/* The shared state machine of the khv-ptes C FMUs (see ptes_core.h): the life cycle, the
 * values and the communication step, with the refusals and messages of the pythonfmu FMUs'
 * slave (fmu_build/runtime/slave.py) and the statuses the FMI standards ask for. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ptes_core.h"

#define REFUSE(...) return ptes_refuse(c, __VA_ARGS__)

static const char *const PHASE[] = {"instantiated", "initialization", "stepping", "terminated"};

static void drop_sim(PtesInstance *c)
{
    free(c->F); free(c->I); free(c->C);
    c->F = c->C = NULL;
    c->I = NULL;
    c->s.have_sim = 0;
    c->s.nF = 0;
}

static void set_defaults(PtesInstance *c)
{
    int k;
    memset(&c->s, 0, sizeof c->s);
    c->s.phase = PTES_INSTANTIATED;
    for (k = 0; k < PTES_NVR; k++) {
        c->vals[k] = ptes_var_start[k];
        if (ptes_var_kind[k] == PTES_INPUT) c->u[ptes_var_src[k]] = ptes_var_start[k];
        if (ptes_var_string[k] && ptes_var_src[k] >= 0)
            snprintf(c->s.str[ptes_var_src[k]], PTES_STR_LEN, "%s", ptes_var_start_str[k]);
    }
}

void ptes_init(PtesInstance *c, const char *name, int logging, const PtesApi *api, PtesLogger logger)
{
    c->logger = logger;
    c->api = api;
    snprintf(c->name, sizeof c->name, "%s", name ? name : "");
    c->logging = logging != 0;
    c->F = c->C = NULL;
    c->I = NULL;
    set_defaults(c);
}

void ptes_release(PtesInstance *c) { drop_sim(c); }

void ptes_reset(PtesInstance *c)
{
    drop_sim(c);
    set_defaults(c);
}

static void params(PtesInstance *c)
{
    int k;
    for (k = 0; k < PTES_NVR; k++)
        if (ptes_var_kind[k] == PTES_PARAMETER && !ptes_var_string[k]) c->P[ptes_var_src[k]] = c->vals[k];
}

static int all_finite(const double *u)
{
    int i;
    for (i = 0; i < PTES_NIN; i++) if (!isfinite(u[i])) return 0;
    return 1;
}

/* the outputs after a change of the inputs (direct feedthrough) */
void ptes_refresh(PtesInstance *c)
{
    if (c->s.have_sim && all_finite(c->u)) ptes_model_hold(c->F, c->I, c->u);
    c->s.dirty = 0;
}

/* the settable Strings against their choices: the index of each in choice[], or refuse */
static PtesStatus choose(PtesInstance *c, int32_t *choice, const char *what)
{
    char got[PTES_STR_LEN + 16], one[PTES_STR_LEN + 16], list[1024];
    int k, j;
    size_t n;
    for (k = 0; k < PTES_NCHOICE; k++) {
        const char *s = c->s.str[k];
        choice[k] = -1;
        for (j = 0; j < ptes_choice_count[k]; j++)
            if (strcmp(s, ptes_choices[ptes_choice_first[k] + j]) == 0) choice[k] = j;
        if (choice[k] >= 0) continue;
        n = 0;
        for (j = 0; j < ptes_choice_count[k] && n < sizeof list; j++)
            n += (size_t)snprintf(list + n, sizeof list - n, "%s%s", j ? ", " : "",
                                  ptes_str_repr(ptes_choices[ptes_choice_first[k] + j], one, sizeof one));
        REFUSE("invalid parameter: %s = %s must be one of [%s] (%s)", ptes_var_name[ptes_choice_var[k]],
               ptes_str_repr(s, got, sizeof got), list, what);
    }
    return PTES_OK;
}

/* build the state arrays from the parameters, or refuse naming the first invalid one */
static PtesStatus ensure_sim(PtesInstance *c, const char *what)
{
    char msg[1024];
    int32_t choice[PTES_NCHOICE_ALLOC] = {0};
    int64_t n;
    params(c);
    if (c->s.have_sim && memcmp(c->P, c->simP, sizeof c->P) == 0 && memcmp(c->s.str, c->s.sim_str, sizeof c->s.str) == 0
        && c->s.sim_t0 == c->s.t_start) return PTES_OK;
    if (choose(c, choice, what)) return PTES_ERROR;
    ptes_model_values(c->P, c->V);
    if (ptes_model_check(c->P, c->V, msg, sizeof msg)) REFUSE("invalid parameter: %s (%s)", msg, what);
    drop_sim(c);
    n = ptes_model_size(c->P, c->V, c->caps);
    c->F = (double *)calloc((size_t)n, sizeof(double));
    c->I = (int64_t *)calloc((size_t)PTES_NI, sizeof(int64_t));
    c->C = (double *)calloc((size_t)PTES_C_LEN, sizeof(double));
    if (!c->F || !c->I || !c->C) { drop_sim(c); REFUSE("%s: out of memory (%lld values)", what, (long long)n); }
    ptes_model_fill(c->P, c->V, c->caps, c->F, c->I, c->s.t_start);
    ptes_evaluate_outputs(c->s.t_start, c->F, c->I);
    ptes_model_port(c->C, choice, c->F[PTES_F_NOW + 2]);   /* TF: now, t0, dt */
    memcpy(c->simP, c->P, sizeof c->P);
    memcpy(c->s.sim_str, c->s.str, sizeof c->s.str);
    memcpy(c->s.sim_choice, choice, sizeof choice);
    c->s.sim_t0 = c->s.t_start;
    c->s.nF = n;
    c->s.have_sim = 1;
    ptes_refresh(c);
    return PTES_OK;
}

/* --- life cycle ------------------------------------------------------------------------ */
PtesStatus ptes_expect(PtesInstance *c, const char *call, int phase)
{
    if (c->s.phase != phase)
        REFUSE("%s is not allowed in %s mode (only in %s mode)", call, PHASE[c->s.phase], PHASE[phase]);
    return PTES_OK;
}

PtesStatus ptes_set_start_time(PtesInstance *c, double start, const char *call)
{
    char r[40];
    if (!isfinite(start)) REFUSE("%s: start time %s must be finite", call, ptes_repr(start, r));
    c->s.t_start = start;
    return PTES_OK;
}

PtesStatus ptes_set_stop_time(PtesInstance *c, int defined, double stop, const char *call)
{
    char r1[40], r2[40];
    if (defined && !(isfinite(stop) && stop >= c->s.t_start))
        REFUSE("%s: stop time %s must be finite and >= the start time %s", call, ptes_repr(stop, r1),
               ptes_repr(c->s.t_start, r2));
    c->s.stop_defined = defined != 0;
    c->s.t_stop = defined ? stop : 0.0;
    return PTES_OK;
}

PtesStatus ptes_enter_init(PtesInstance *c, const char *call)
{
    if (ptes_expect(c, call, PTES_INSTANTIATED)) return PTES_ERROR;
    c->s.phase = PTES_INITIALIZATION;
    return PTES_OK;
}

PtesStatus ptes_exit_init(PtesInstance *c, const char *call)
{
    if (ptes_expect(c, call, PTES_INITIALIZATION) || ensure_sim(c, call)) return PTES_ERROR;
    c->s.phase = PTES_STEPPING;
    return PTES_OK;
}

PtesStatus ptes_terminate(PtesInstance *c, const char *call)
{
    if (ptes_expect(c, call, PTES_STEPPING)) return PTES_ERROR;
    c->s.phase = PTES_TERMINATED;
    return PTES_OK;
}

/* --- values ---------------------------------------------------------------------------- */
PtesStatus ptes_unknown_vr(PtesInstance *c, uint64_t vr, uint64_t count)
{
    REFUSE("unknown value reference %llu (this FMU has 0..%llu)", (unsigned long long)vr,
           (unsigned long long)(count - 1));
}

PtesStatus ptes_wrong_type(PtesInstance *c, const char *name, uint64_t vr, int string)
{
    const char *real = c->api->real;
    REFUSE("%s (value reference %llu) is a %s variable, not a %s one: use %sGet/Set%s", name,
           (unsigned long long)vr, string ? real : "String", string ? "String" : real, c->api->prefix,
           string ? real : "String");
}

/* a value read before initialization mode, where the FMI version does not allow it (ptes_get_begin) */
PtesStatus ptes_get_refused(PtesInstance *c, const char *call)
{
    REFUSE("%s before %sEnterInitializationMode: the FMI %s standard allows reading values only from "
           "initialization mode on", call, c->api->prefix, c->api->version);
}

/* an output read before stepping mode (ptes_get_check) */
PtesStatus ptes_output_check(PtesInstance *c, int k, const char *call)
{
    char what[96];
    if (c->s.phase == PTES_INSTANTIATED)
        REFUSE("%s: output %s has no start value; it is calculated from %sEnterInitializationMode on", call,
               ptes_var_name[k], c->api->prefix);
    snprintf(what, sizeof what, "%s of an output", call);
    return ensure_sim(c, what);
}

const char *ptes_get_string(const PtesInstance *c, int k)
{
    return ptes_var_src[k] >= 0 ? c->s.str[ptes_var_src[k]] : ptes_var_start_str[k];
}

/* a parameter may be set before fmi*ExitInitializationMode, to a value of its structure */
static PtesStatus param_check(PtesInstance *c, int k, double x, const char *str)
{
    char r1[40], r2[40];
    int j;
    const char *name = ptes_var_name[k];
    if (c->s.phase != PTES_INSTANTIATED && c->s.phase != PTES_INITIALIZATION) {
        if (str) REFUSE("parameter %s is fixed: it can be set only before %sExitInitializationMode (refused "
                        "'%s'; it stays '%s')", name, c->api->prefix, str, ptes_get_string(c, k));
        REFUSE("parameter %s is fixed: it can be set only before %sExitInitializationMode (refused %s; it "
               "stays %s)", name, c->api->prefix, ptes_repr(x, r1), ptes_repr(c->vals[k], r2));
    }
    for (j = 0; !str && j < PTES_NSTRUCT; j++)
        if (ptes_struct_p[j] == ptes_var_src[k] && isfinite(x) && x >= 0 && (x > 0) != ptes_struct_positive[j])
            REFUSE("parameter %s = %s is structural in this C FMU: it was built for %s %s (the diagram's blocks "
                   "depend on it); use the pythonfmu FMU (ptes fmu build) for %s %s", name, ptes_repr(x, r1),
                   name, ptes_struct_positive[j] ? "> 0" : "= 0", name, ptes_struct_positive[j] ? "= 0" : "> 0");
    if (str && ptes_var_src[k] < 0 && strcmp(str, ptes_var_start_str[k]) != 0)
        REFUSE("parameter %s = '%s': this C FMU is built for %s = '%s' only (other values change the diagram's "
               "blocks); use the pythonfmu FMU (ptes fmu build) for other values", name, str, name,
               ptes_var_start_str[k]);
    return PTES_OK;
}

/* what ptes_set_real_check does not accept at once: an output, a parameter, an input after
 * fmi*Terminate or not finite */
PtesStatus ptes_set_real_checks(PtesInstance *c, int k, double x)
{
    char r1[40], r2[40];
    int kind = ptes_var_kind[k];
    if (kind == PTES_OUTPUT) REFUSE("output %s cannot be set", ptes_var_name[k]);
    if (kind == PTES_PARAMETER) return param_check(c, k, x, NULL);
    if (c->s.phase == PTES_TERMINATED)
        REFUSE("input %s cannot be set after %sTerminate", ptes_var_name[k], c->api->prefix);
    if (!isfinite(x)) {
        ptes_log(c, PTES_DISCARD, "input %s = %s is not finite: refused, %s keeps its value %s", ptes_var_name[k],
                 ptes_repr(x, r1), ptes_var_name[k], ptes_repr(c->vals[k], r2));
        return PTES_DISCARD;
    }
    return PTES_OK;
}

PtesStatus ptes_set_string_check(PtesInstance *c, int k, const char *x)
{
    return param_check(c, k, 0.0, x ? x : "");
}

void ptes_set_string(PtesInstance *c, int k, const char *x)
{
    if (ptes_var_src[k] >= 0) snprintf(c->s.str[ptes_var_src[k]], PTES_STR_LEN, "%s", x ? x : "");
}

PtesStatus ptes_no_such(PtesInstance *c, const char *type, const uint32_t vr[], size_t n)
{
    char list[512];
    size_t i, k = 0;
    if (n == 0) return PTES_OK;
    list[0] = 0;
    for (i = 0; i < n && k < sizeof list - 16; i++)
        k += (size_t)snprintf(list + k, sizeof list - k, "%s%lu", i ? ", " : "", vr ? (unsigned long)vr[i] : 0UL);
    REFUSE("this FMU has no %s variables (value references %s asked)", type, list);
}

PtesStatus ptes_unsupported(PtesInstance *c, const char *what)
{
    REFUSE("%s is not supported by this FMU (the model description declares it so)", what);
}

/* --- the communication step -------------------------------------------------------------- */
static const char *input_name(char *name, size_t len)
{
    int k;
    for (k = 0; k < PTES_NVR; k++) if (ptes_var_kind[k] == PTES_INPUT) break;
    snprintf(name, len, "%s", ptes_var_name[k]);
    if (strchr(name, '[')) *strchr(name, '[') = 0;
    return name;
}

/* a step past the stop time, or one of more than PTES_MAX_STEPS internal steps (refused before
 * the kernel runs: it would not return) */
static int step_bounds(const PtesInstance *c, double t, double h, char *why, size_t len)
{
    char r1[40], r2[40], r3[40];
    double dt = c->F[PTES_F_NOW + 2], end = t + h;
    if (c->s.stop_defined && end > c->s.t_stop + 1e-3 * dt + 1e-12 * fabs(c->s.t_stop)) {
        snprintf(why, len, "the step ends at t + h = %s, past the stop time %s (the FMI standard: an error)",
                 ptes_repr(end, r1), ptes_repr(c->s.t_stop, r2));
        return 1;
    }
    if (h / dt > PTES_MAX_STEPS) {
        snprintf(why, len, "communication step h = %s needs %s internal steps of dt = %s s; this FMU takes at "
                 "most 100000000 per doStep (split the step)", ptes_repr(h, r1), ptes_repr(h / dt, r2),
                 ptes_repr(dt, r3));
        return 1;
    }
    return 0;
}

/* the first communication step longer than the model's comm_checks allow: a warning, once */
static PtesStatus coarse_step(PtesInstance *c, double t, double h)
{
    char msg[1024], r1[40], r2[40];
    if (c->s.warned || !ptes_model_comm_check(c->simP, c->V, h, msg, sizeof msg)) return PTES_OK;
    c->s.warned = 1;
    ptes_log(c, PTES_WARNING, "doStep(t = %s, h = %s): %s; the step goes on (this warning is given once)",
             ptes_repr(t, r1), ptes_repr(h, r2), msg);
    return PTES_WARNING;
}

/* a step the model cannot take (a sample or its polynomial not finite) is discarded, with
 * nothing changed, and so is a step that diverged (stopped there); a call out of sequence or an
 * illegal t or h is an error */
/* why a step that did not run (r: the kernel's code, -1: not called) was rejected; its status */
static PtesStatus rejected(PtesInstance *c, double t, double h, int r, char *why, size_t len)
{
    char r1[40], r2[40], lst[512], name[64];
    if (c->s.phase != PTES_STEPPING)
        snprintf(why, len, "doStep %s %s%s", c->s.phase == PTES_TERMINATED ? "after" : "before",
                 c->api->prefix, c->s.phase == PTES_TERMINATED ? "Terminate" : "ExitInitializationMode");
    else if (!(0.0 < h && h < INFINITY))
        snprintf(why, len, "communication step h = %s must be a finite number > 0", ptes_repr(h, r1));
    else if (r == 2 || r == 4) {
        ptes_list(c->C + PTES_C_U, PTES_NIN, 0, lst, sizeof lst);
        if (r == 2) snprintf(why, len, "input sample %s(%s) = %s must be finite (state left unchanged)",
                             input_name(name, sizeof name), ptes_repr(t, r1), lst);
        else snprintf(why, len, "input '%s': the step polynomial from the samples %s is not finite (state "
                      "left unchanged)", input_name(name, sizeof name), lst);
        return PTES_DISCARD;
    } else if (r == 3)
        snprintf(why, len, "sample time %s is before the newest sample at %s (state left unchanged)",
                 ptes_repr(t, r1), ptes_repr(c->C[PTES_C_U + PTES_NIN], r2));
    else if (!step_bounds(c, t, h, why, len))      /* r == 1: the kernel's BAD_TIME */
        snprintf(why, len, "the step starts at t = %s but the FMU is at t = %s (doStep must start at the "
                 "last communication point)", ptes_repr(t, r1), ptes_repr(c->F[PTES_F_NOW], r2));
    return PTES_ERROR;
}

PtesStatus ptes_do_step(PtesInstance *c, double t, double h, double *reached)
{
    char why[1024], r1[40], r2[40];
    PtesStatus st;
    int r = -1;
    if (c->s.phase == PTES_STEPPING && c->s.have_sim && 0.0 < h && h < INFINITY) {
        if (step_bounds(c, t, h, why, sizeof why)) r = 1;      /* refused before the kernel runs */
        else {
            memcpy(c->C + PTES_C_U, c->u, sizeof c->u);
            r = ptes_cosim_step(c->F, c->I, c->REC, c->C, t, h);
        }
    }
    *reached = c->s.have_sim ? c->F[PTES_F_NOW] : c->s.t_start;
    if (r == 0) { c->s.dirty = PTES_FEEDTHROUGH; return coarse_step(c, t, h); }
    if (r == 5) {          /* DIVERGED: the kernel stopped at a state that is not finite */
        double v;
        char r3[40], r4[40];
        const char *what = ptes_nonfinite_state(c->F, &v);
        c->s.dirty = PTES_FEEDTHROUGH;
        ptes_log(c, PTES_DISCARD, "doStep(t = %s, h = %s) stopped: diverged at t = %s s: %s = %s; the step "
                 "stopped there (the outputs are those of that time)", ptes_repr(t, r1), ptes_repr(h, r2),
                 ptes_repr(c->F[PTES_F_NOW], r3), what, ptes_repr(v, r4));
        return PTES_DISCARD;
    }
    st = rejected(c, t, h, r, why, sizeof why);
    ptes_log(c, st, "doStep(t = %s, h = %s) rejected: %s", ptes_repr(t, r1), ptes_repr(h, r2), why);
    return st;
}
