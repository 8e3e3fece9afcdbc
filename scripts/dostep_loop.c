/* The FMI calls of one co-simulation step made from C, timed: the baseline
 * that fmpy's plain FMU2Slave loop is compared with (scripts/bench_nonlinear.py).
 *
 * usage: dostep_loop LIB GUID RESOURCE_URI STEPS H VR_OMEGA VR_OMEGA_DOT
 *                    VR_QSTART1|-1 QSTART1 [VR_OUT ...]
 *
 * Instantiates the Co-Simulation FMU, sets q_start[1] (if its value reference
 * is not -1) in initialization mode, then STEPS times: fmi2SetReal(omega,
 * omega_dot) along the paper's spin-up, fmi2DoStep(t, H), fmi2GetReal of the
 * VR_OUT value references. Prints the seconds per step of that loop (one
 * number, CLOCK_MONOTONIC) on stdout; exit status 1 on any failed call.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "fmi2FunctionTypes.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env;
    (void)name;
    (void)status;
    (void)category;
    (void)message;
}

/* omega (rad/s) and omega_dot (rad/s^2) of the paper's spin-up (Omega_s = 2 pi
 * rad/s, T = 25 s), as scripts/bench_dostep.py's spinup(t) for t <= T:
 * omega = Omega_s (t/T - sin(2 pi t/T)/(2 pi)). */
static void spinup(double t, double *w, double *wd) {
    const double ws = 2.0 * M_PI, tr = 25.0;
    *w = ws * (t / tr - sin(2.0 * M_PI * t / tr) / (2.0 * M_PI));
    *wd = ws / tr * (1.0 - cos(2.0 * M_PI * t / tr));
}

static void *sym(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) {
        fprintf(stderr, "missing symbol %s\n", name);
        exit(1);
    }
    return f;
}

int main(int argc, char **argv) {
    if (argc < 10) {
        fprintf(stderr, "usage: %s LIB GUID RESOURCE_URI STEPS H VR_OMEGA VR_OMEGA_DOT VR_QSTART1|-1 QSTART1 [VR_OUT ...]\n",
                argv[0]);
        return 2;
    }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 1;
    }
    fmi2InstantiateTYPE *instantiate = (fmi2InstantiateTYPE *)sym(lib, "fmi2Instantiate");
    fmi2SetupExperimentTYPE *setup = (fmi2SetupExperimentTYPE *)sym(lib, "fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE *enter = (fmi2EnterInitializationModeTYPE *)sym(lib, "fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE *exit_init = (fmi2ExitInitializationModeTYPE *)sym(lib, "fmi2ExitInitializationMode");
    fmi2SetRealTYPE *set_real = (fmi2SetRealTYPE *)sym(lib, "fmi2SetReal");
    fmi2GetRealTYPE *get_real = (fmi2GetRealTYPE *)sym(lib, "fmi2GetReal");
    fmi2DoStepTYPE *do_step = (fmi2DoStepTYPE *)sym(lib, "fmi2DoStep");
    fmi2TerminateTYPE *terminate = (fmi2TerminateTYPE *)sym(lib, "fmi2Terminate");
    fmi2FreeInstanceTYPE *free_instance = (fmi2FreeInstanceTYPE *)sym(lib, "fmi2FreeInstance");

    long steps = atol(argv[4]);
    double h = atof(argv[5]);
    fmi2ValueReference in_vr[2] = {(fmi2ValueReference)atol(argv[6]), (fmi2ValueReference)atol(argv[7])};
    long vr_q = atol(argv[8]);
    double q1 = atof(argv[9]);
    size_t nout = (size_t)(argc - 10);
    fmi2ValueReference out_vr[64];
    double out_val[64];
    if (nout > 64) {
        fprintf(stderr, "at most 64 outputs\n");
        return 2;
    }
    for (size_t i = 0; i < nout; i++) {
        out_vr[i] = (fmi2ValueReference)atol(argv[10 + i]);
    }

    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = instantiate("c", fmi2CoSimulation, argv[2], argv[3], &cb, fmi2False, fmi2False);
    if (!c || setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) > fmi2Warning || enter(c) > fmi2Warning) {
        fprintf(stderr, "instantiation failed\n");
        return 1;
    }
    if (vr_q >= 0) {
        fmi2ValueReference v = (fmi2ValueReference)vr_q;
        if (set_real(c, &v, 1, &q1) > fmi2Warning) {
            fprintf(stderr, "setting q_start[1] failed\n");
            return 1;
        }
    }
    if (exit_init(c) > fmi2Warning) {
        fprintf(stderr, "exitInitializationMode failed\n");
        return 1;
    }
    struct timespec a, b;
    double in_val[2];
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (long k = 0; k < steps; k++) {
        double t = (double)k * h;
        spinup(t, &in_val[0], &in_val[1]);
        set_real(c, in_vr, 2, in_val);
        if (do_step(c, t, h, fmi2True) != fmi2OK) {
            fprintf(stderr, "doStep failed at t = %g\n", t);
            return 1;
        }
        if (nout > 0) {
            get_real(c, out_vr, nout, out_val);
        }
    }
    clock_gettime(CLOCK_MONOTONIC, &b);
    double el = (double)(b.tv_sec - a.tv_sec) + 1e-9 * (double)(b.tv_nsec - a.tv_nsec);
    printf("%.9e\n", el / (double)steps);
    terminate(c);
    free_instance(c);
    return 0;
}
