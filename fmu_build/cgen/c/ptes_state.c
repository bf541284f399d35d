/* FMU states of the khv-ptes C FMUs: one serialized blob (magic, instantiation token, the
 * 64-bit FNV-1a checksum of the payload, then the payload: the scalars, the values, the arrays),
 * checked before anything of it is used: the checksum, the structure, then every scalar
 * restored (finite, in range) and the parameters against the model's checks. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "ptes_core.h"

#define REFUSE(...) return ptes_refuse(c, __VA_ARGS__)
#define MAGIC "PTES-C-FMU-STATE"
#define TOKEN_LEN 64
#define HEAD (16 + TOKEN_LEN + 8)      /* magic, token, checksum */
#define VALUES (sizeof(double) * (size_t)(PTES_NVR + PTES_NIN + PTES_NP))

typedef struct { size_t size; unsigned char data[1]; } Blob;

static size_t state_size(const PtesScalars *s)
{
    size_t n = HEAD + sizeof(PtesScalars) + VALUES;
    if (s->have_sim)
        n += sizeof(double) * (size_t)(s->nF + PTES_C_LEN) + sizeof(int64_t) * (size_t)(PTES_NI + PTES_NDELAY);
    return n;
}

/* 64-bit FNV-1a of the payload (everything after the header) */
static uint64_t checksum(const unsigned char *d, size_t n)
{
    uint64_t h = 14695981039346656037ULL;
    size_t i;
    for (i = 0; i < n; i++) { h ^= d[i]; h *= 1099511628211ULL; }
    return h;
}

#define PUT(p, len) do { memcpy(d, (p), (len)); d += (len); } while (0)
#define GET(p, len) do { memcpy((p), d, (len)); d += (len); } while (0)

static void write_state(const PtesInstance *c, unsigned char *d)
{
    char token[TOKEN_LEN] = {0};
    strncpy(token, PTES_INSTANTIATION_TOKEN, TOKEN_LEN - 1);
    unsigned char *sum;
    uint64_t h;
    PUT(MAGIC, 16); PUT(token, TOKEN_LEN);
    sum = d;
    d += 8;
    PUT(&c->s, sizeof(PtesScalars));
    PUT(c->vals, sizeof c->vals); PUT(c->u, sizeof c->u); PUT(c->simP, sizeof c->simP);
    if (c->s.have_sim) {
        PUT(c->F, sizeof(double) * (size_t)c->s.nF); PUT(c->C, sizeof(double) * (size_t)PTES_C_LEN);
        PUT(c->I, sizeof(int64_t) * (size_t)PTES_NI); PUT(c->caps, sizeof(int64_t) * (size_t)PTES_NDELAY);
    }
    h = checksum(sum + 8, (size_t)(d - sum - 8));
    memcpy(sum, &h, 8);
}

static int flag(int64_t x) { return x == 0 || x == 1; }

/* NULL when the bytes are a state of this model and build, else the reason */
static const char *check_state(const unsigned char *d, size_t size, PtesScalars *s)
{
    char token[TOKEN_LEN + 1] = {0};
    int k;
    if (size < HEAD + sizeof(PtesScalars) || memcmp(d, MAGIC, 16) != 0) return "not a state of a khv-ptes C FMU";
    uint64_t sum;
    memcpy(token, d + 16, TOKEN_LEN);
    if (strcmp(token, PTES_INSTANTIATION_TOKEN) != 0) return "the state belongs to another model or build";
    memcpy(&sum, d + 16 + TOKEN_LEN, 8);
    if (sum != checksum(d + HEAD, size - HEAD)) return "the checksum does not match: corrupt or truncated";
    memcpy(s, d + HEAD, sizeof(PtesScalars));
    if (s->phase < 0 || s->phase > 3 || !flag(s->have_sim) || s->nF < 0 || s->nF > ((int64_t)1 << 40)
        || (s->phase >= PTES_STEPPING && !s->have_sim) || !flag(s->dirty) || !flag(s->stop_defined)
        || !flag(s->warned))
        return "corrupt header";
    if (!isfinite(s->t_start) || !isfinite(s->sim_t0) || !isfinite(s->t_stop)
        || (s->stop_defined && s->t_stop < s->t_start))
        return "a time is not finite or out of range";
    for (k = 0; k < PTES_NCHOICE; k++)
        if (!memchr(s->str[k], 0, PTES_STR_LEN) || !memchr(s->sim_str[k], 0, PTES_STR_LEN)
            || s->sim_choice[k] < 0 || s->sim_choice[k] >= ptes_choice_count[k])
            return "corrupt header";
    if (state_size(s) != size) return "wrong length";
    return NULL;
}

/* NULL when the arrays and the values of a state with a simulation are consistent: the inputs
 * finite, the parameters it was built with valid, the arrays in bounds with finite times */
static const char *arrays_invalid(const unsigned char *d, const PtesScalars *s, const double *F, const int64_t *I,
                                  const double *C)
{
    double u[PTES_NIN], P[PTES_NP], V[PTES_NV];
    char msg[1024];
    int i;
    d += HEAD + sizeof(PtesScalars) + sizeof(double) * (size_t)PTES_NVR;
    memcpy(u, d, sizeof u);
    memcpy(P, d + sizeof u, sizeof P);
    for (i = 0; i < PTES_NIN; i++) if (!isfinite(u[i])) return "an input is not finite";
    ptes_model_values(P, V);
    if (ptes_model_check(P, V, msg, sizeof msg)) return "its parameters are invalid";
    if (!ptes_model_arrays_ok(F, s->nF, I, C, P) || F[PTES_F_NOW + 1] != s->sim_t0) return "inconsistent arrays";
    return NULL;
}

static PtesStatus read_state(PtesInstance *c, const unsigned char *d, size_t size, const char *call)
{
    PtesScalars s;
    const char *why = check_state(d, size, &s);
    double *F = NULL, *C = NULL;
    int64_t *I = NULL;
    if (why) REFUSE("%s: the serialized state is invalid (%s); the instance is unchanged", call, why);
    if (s.have_sim) {
        const unsigned char *a = d + HEAD + sizeof(PtesScalars) + VALUES;
        F = (double *)malloc(sizeof(double) * (size_t)(s.nF > 0 ? s.nF : 1));
        C = (double *)malloc(sizeof(double) * (size_t)PTES_C_LEN);
        I = (int64_t *)malloc(sizeof(int64_t) * (size_t)PTES_NI);
        if (!F || !C || !I) { free(F); free(C); free(I); REFUSE("%s: out of memory; the instance is unchanged", call); }
        memcpy(F, a, sizeof(double) * (size_t)s.nF);
        memcpy(C, a + sizeof(double) * (size_t)s.nF, sizeof(double) * (size_t)PTES_C_LEN);
        memcpy(I, a + sizeof(double) * (size_t)(s.nF + PTES_C_LEN), sizeof(int64_t) * (size_t)PTES_NI);
        why = arrays_invalid(d, &s, F, I, C);
        if (why) {
            free(F); free(C); free(I);
            REFUSE("%s: the serialized state is invalid (%s); the instance is unchanged", call, why);
        }
    }
    free(c->F); free(c->I); free(c->C);
    d += HEAD;
    GET(&c->s, sizeof(PtesScalars));
    GET(c->vals, sizeof c->vals); GET(c->u, sizeof c->u); GET(c->simP, sizeof c->simP);
    c->F = F; c->C = C; c->I = I;
    ptes_model_values(c->simP, c->V);
    if (s.have_sim) {
        GET(c->F, sizeof(double) * (size_t)s.nF); GET(c->C, sizeof(double) * (size_t)PTES_C_LEN);
        GET(c->I, sizeof(int64_t) * (size_t)PTES_NI); GET(c->caps, sizeof(int64_t) * (size_t)PTES_NDELAY);
    }
    return PTES_OK;
}

PtesStatus ptes_state_get(PtesInstance *c, void **state, const char *call)
{
    size_t n = state_size(&c->s);
    Blob *b;
    if (!state) REFUSE("%s: no place for the state given (NULL)", call);
    b = (Blob *)realloc(*state, sizeof(Blob) + n);
    if (!b) REFUSE("%s: out of memory", call);
    b->size = n;
    write_state(c, b->data);
    *state = b;
    return PTES_OK;
}

PtesStatus ptes_state_set(PtesInstance *c, const void *state, const char *call)
{
    if (!state) REFUSE("%s: no state given (NULL); the instance is unchanged", call);
    return read_state(c, ((const Blob *)state)->data, ((const Blob *)state)->size, call);
}

void ptes_state_free(void **state)
{
    if (state) { free(*state); *state = NULL; }
}

PtesStatus ptes_state_size(PtesInstance *c, const void *state, size_t *size, const char *call)
{
    if (!state || !size) REFUSE("%s: no state given (NULL)", call);
    *size = ((const Blob *)state)->size;
    return PTES_OK;
}

PtesStatus ptes_state_serialize(PtesInstance *c, const void *state, unsigned char *bytes, size_t size,
                                const char *call)
{
    if (!state || !bytes || size < ((const Blob *)state)->size)
        REFUSE("%s: no state, or the buffer is too small", call);
    memcpy(bytes, ((const Blob *)state)->data, ((const Blob *)state)->size);
    return PTES_OK;
}

PtesStatus ptes_state_deserialize(PtesInstance *c, const unsigned char *bytes, size_t size, void **state,
                                  const char *call)
{
    PtesScalars s;
    const char *why = bytes ? check_state(bytes, size, &s) : "no bytes";
    Blob *b;
    if (why) REFUSE("%s: the serialized state is invalid (%s)", call, why);
    if (!state) REFUSE("%s: no place for the state given (NULL)", call);
    b = (Blob *)realloc(*state, sizeof(Blob) + size);
    if (!b) REFUSE("%s: out of memory", call);
    b->size = size;
    memcpy(b->data, bytes, size);
    *state = b;
    return PTES_OK;
}
