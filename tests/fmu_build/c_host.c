/* A C host without Python: dlopen the controller and plant C FMUs, run the paper's scalar
 * loop with a Jacobi master and check theta_hat and Gamma against their prescribed values.
 *
 * usage: c_host CTRL.so CTRL_GUID PLANT.so PLANT_GUID VR_Y VR_THETA VR_THETA_HAT VR_GAMMA
 *               VR_PLANT_THETA VR_PLANT_Y T_END H
 * prints: max |theta_hat - 2| on [50, T_END], max |Gamma + 1.25| on [25, 37] (the window of
 * docs/fmu.md section 5: Gamma is exact from 4T - 2 delta_xi T = 25 s until theta moves), the
 * seconds from loading to the first doStep and per communication step; exit 0 when both
 * are within 2e-3 and 1e-3 (only checked when T_END >= 50).
 */
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

typedef void *Comp;
typedef void (*Logger)(void *, const char *, int, const char *, const char *, ...);
typedef struct {
    Logger logger;
    void *(*alloc)(size_t, size_t);
    void (*free)(void *);
    void (*step_finished)(void *, int);
    void *env;
} Callbacks;
typedef Comp (*Instantiate)(const char *, int, const char *, const char *, const Callbacks *, int, int);
typedef int (*Setup)(Comp, int, double, double, int, double);
typedef int (*Mode)(Comp);
typedef int (*GetReal)(Comp, const unsigned *, size_t, double *);
typedef int (*SetReal)(Comp, const unsigned *, size_t, const double *);
typedef int (*DoStep)(Comp, double, double, int);
typedef void (*FreeInstance)(Comp);

typedef struct {
    Instantiate inst;
    Setup setup;
    Mode enter, exit_, term;
    GetReal get;
    SetReal set;
    DoStep step;
    FreeInstance free_;
    Comp c;
} Fmu;

static void logger(void *env, const char *name, int status, const char *cat, const char *fmt, ...)
{
    va_list ap;
    (void)env; (void)cat;
    fprintf(stderr, "[%s status %d] ", name, status);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fprintf(stderr, "\n");
}

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void *sym(void *lib, const char *name)
{
    void *p = dlsym(lib, name);
    if (!p) { fprintf(stderr, "missing %s\n", name); exit(3); }
    return p;
}

static void load(Fmu *f, const char *path, const char *guid, const char *name, const Callbacks *cb)
{
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen %s: %s\n", path, dlerror()); exit(3); }
    *(void **)&f->inst = sym(lib, "fmi2Instantiate");
    *(void **)&f->setup = sym(lib, "fmi2SetupExperiment");
    *(void **)&f->enter = sym(lib, "fmi2EnterInitializationMode");
    *(void **)&f->exit_ = sym(lib, "fmi2ExitInitializationMode");
    *(void **)&f->term = sym(lib, "fmi2Terminate");
    *(void **)&f->get = sym(lib, "fmi2GetReal");
    *(void **)&f->set = sym(lib, "fmi2SetReal");
    *(void **)&f->step = sym(lib, "fmi2DoStep");
    *(void **)&f->free_ = sym(lib, "fmi2FreeInstance");
    f->c = f->inst(name, 1, guid, "", cb, 0, 0);
    if (!f->c || f->setup(f->c, 0, 0.0, 0.0, 0, 0.0) || f->enter(f->c) || f->exit_(f->c)) {
        fprintf(stderr, "initialising %s failed\n", name);
        exit(3);
    }
}

int main(int argc, char **argv)
{
    Callbacks cb = {logger, calloc, free, NULL, NULL};
    Fmu ctrl, plant;
    unsigned vy, vth, vthh, vg, vpth, vpy;
    double t_end, h, t0, t_first = 0, t_loop, th, y, out[2], err_th = 0, err_g = 0;
    long k, n;
    if (argc != 13) { fprintf(stderr, "usage: see the source\n"); return 2; }
    vy = (unsigned)atoi(argv[5]); vth = (unsigned)atoi(argv[6]); vthh = (unsigned)atoi(argv[7]);
    vg = (unsigned)atoi(argv[8]); vpth = (unsigned)atoi(argv[9]); vpy = (unsigned)atoi(argv[10]);
    t_end = atof(argv[11]);
    h = atof(argv[12]);
    t0 = now();
    load(&ctrl, argv[1], argv[2], "ctrl", &cb);
    load(&plant, argv[3], argv[4], "plant", &cb);
    n = lround(t_end / h);
    t_loop = now();
    for (k = 0; k < n; k++) {
        double t = k * h;
        unsigned vrs[2];
        vrs[0] = vthh; vrs[1] = vg;
        if (ctrl.get(ctrl.c, &vth, 1, &th)) return 4;
        if (plant.set(plant.c, &vpth, 1, &th) || plant.get(plant.c, &vpy, 1, &y)) return 4;
        if (ctrl.set(ctrl.c, &vy, 1, &y)) return 4;
        if (ctrl.get(ctrl.c, vrs, 2, out)) return 4;
        if (t >= 50.0 && fabs(out[0] - 2.0) > err_th) err_th = fabs(out[0] - 2.0);
        if (t >= 25.0 && t <= 37.0 && fabs(out[1] + 1.25) > err_g) err_g = fabs(out[1] + 1.25);
        if (ctrl.step(ctrl.c, t, h, 1) || plant.step(plant.c, t, h, 1)) { fprintf(stderr, "doStep failed\n"); return 4; }
        if (k == 0) t_first = now() - t0;
    }
    t_loop = now() - t_loop;
    ctrl.term(ctrl.c); plant.term(plant.c);
    ctrl.free_(ctrl.c); plant.free_(plant.c);
    printf("theta_hat_err %.6g\nGamma_err %.6g\nfirst_step_s %.6g\nper_step_s %.6g\nsteps %ld\n",
           err_th, err_g, t_first, t_loop / (double)n, n);
    if (t_end >= 50.0 && !(err_th <= 2e-3 && err_g <= 1e-3)) return 1;
    return 0;
}
