/*
 * A minimal FMI 2.0 Co-Simulation importer in portable C, built for every platform the FMU
 * ships (host gcc for linux64, x86_64-w64-mingw32-gcc for win64, aarch64-linux-gnu-gcc for
 * aarch64-linux) and run there (natively, under wine64, under qemu-aarch64) by
 * tests/platforms/test_platforms.py, which compares the printed outputs across platforms.
 *
 * Usage: driver LIBRARY RESOURCE_URI GUID STEP STEPS EVERY [ARG...]
 *   p VR VALUE   set Real VR to VALUE once, before fmi2EnterInitializationMode (parameters)
 *   r VR A B     set Real VR to A + B t before initialization and before every step (inputs)
 *   o VR         print Real VR
 * Prints "t v1 v2 ..." (%.17g) after initialization and after every EVERY-th step; exits 0 when
 * every call returned fmi2OK, 1 on a usage error, 2 if the library or a function is missing,
 * 3 on an fmi2 status other than fmi2OK.
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#include <windows.h>
typedef HMODULE library_t;
static library_t open_library(const char *path) { return LoadLibraryA(path); }
static void *symbol(library_t lib, const char *name) { return (void *)GetProcAddress(lib, name); }
#else
#include <dlfcn.h>
typedef void *library_t;
static library_t open_library(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *symbol(library_t lib, const char *name) { return dlsym(lib, name); }
#endif

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Boolean;
typedef int fmi2Status; /* fmi2OK = 0 */
typedef const char *fmi2String;

typedef struct {
    void (*logger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

typedef fmi2Component (*instantiate_t)(fmi2String, int, fmi2String, fmi2String,
                                       const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
typedef fmi2Status (*setup_t)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean,
                              fmi2Real);
typedef fmi2Status (*component_t)(fmi2Component);
typedef void (*free_t)(fmi2Component);
typedef fmi2Status (*real_t)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *);
typedef fmi2Status (*set_real_t)(fmi2Component, const fmi2ValueReference *, size_t,
                                 const fmi2Real *);
typedef fmi2Status (*do_step_t)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env;
    fprintf(stderr, "[%s] %d %s: %s\n", name ? name : "?", status, category ? category : "?",
            message ? message : "");
}

#define MAX_ARGS 256
static fmi2ValueReference p_vr[MAX_ARGS], r_vr[MAX_ARGS], o_vr[MAX_ARGS];
static double p_value[MAX_ARGS], r_a[MAX_ARGS], r_b[MAX_ARGS], o_value[MAX_ARGS];
static size_t n_p, n_r, n_o;

static void *need(library_t lib, const char *name) {
    void *f = symbol(lib, name);
    if (!f) {
        fprintf(stderr, "driver: the library has no %s\n", name);
        exit(2);
    }
    return f;
}

static void check(fmi2Status status, const char *call) {
    if (status != 0) {
        fprintf(stderr, "driver: %s returned status %d\n", call, status);
        exit(3);
    }
}

int main(int argc, char **argv) {
    if (argc < 7) {
        fprintf(stderr, "usage: driver LIBRARY RESOURCE_URI GUID STEP STEPS EVERY [ARG...]\n");
        return 1;
    }
    double h = strtod(argv[4], NULL);
    long steps = strtol(argv[5], NULL, 10), every = strtol(argv[6], NULL, 10);
    if (!(h > 0) || steps < 0 || every < 1) {
        fprintf(stderr, "driver: STEP > 0, STEPS >= 0 and EVERY >= 1 needed\n");
        return 1;
    }
    for (int i = 7; i < argc; i++) {
        if (n_p == MAX_ARGS || n_r == MAX_ARGS || n_o == MAX_ARGS) {
            fprintf(stderr, "driver: more than %d arguments of a kind\n", MAX_ARGS);
            return 1;
        }
        if (!strcmp(argv[i], "p") && i + 2 < argc) {
            p_vr[n_p] = (fmi2ValueReference)strtoul(argv[i + 1], NULL, 10);
            p_value[n_p++] = strtod(argv[i + 2], NULL);
            i += 2;
        } else if (!strcmp(argv[i], "r") && i + 3 < argc) {
            r_vr[n_r] = (fmi2ValueReference)strtoul(argv[i + 1], NULL, 10);
            r_a[n_r] = strtod(argv[i + 2], NULL);
            r_b[n_r++] = strtod(argv[i + 3], NULL);
            i += 3;
        } else if (!strcmp(argv[i], "o") && i + 1 < argc) {
            o_vr[n_o++] = (fmi2ValueReference)strtoul(argv[i + 1], NULL, 10);
            i += 1;
        } else {
            fprintf(stderr, "driver: cannot read argument '%s'\n", argv[i]);
            return 1;
        }
    }
    library_t lib = open_library(argv[1]);
    if (!lib) {
        fprintf(stderr, "driver: cannot load %s\n", argv[1]);
        return 2;
    }
    instantiate_t instantiate = (instantiate_t)need(lib, "fmi2Instantiate");
    setup_t setup = (setup_t)need(lib, "fmi2SetupExperiment");
    component_t enter = (component_t)need(lib, "fmi2EnterInitializationMode");
    component_t exit_init = (component_t)need(lib, "fmi2ExitInitializationMode");
    component_t terminate = (component_t)need(lib, "fmi2Terminate");
    free_t free_instance = (free_t)need(lib, "fmi2FreeInstance");
    real_t get_real = (real_t)need(lib, "fmi2GetReal");
    set_real_t set_real = (set_real_t)need(lib, "fmi2SetReal");
    do_step_t do_step = (do_step_t)need(lib, "fmi2DoStep");

    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c = instantiate("driver", 1 /* fmi2CoSimulation */, argv[3], argv[2],
                                  &callbacks, 0, 0);
    if (!c) {
        fprintf(stderr, "driver: fmi2Instantiate returned NULL\n");
        return 3;
    }
    double t = 0.0, input[MAX_ARGS];
    check(setup(c, 0, 0.0, 0.0, 0, 0.0), "fmi2SetupExperiment");
    if (n_p) check(set_real(c, p_vr, n_p, p_value), "fmi2SetReal (parameters)");
    for (size_t k = 0; k < n_r; k++) input[k] = r_a[k] + r_b[k] * t;
    if (n_r) check(set_real(c, r_vr, n_r, input), "fmi2SetReal (inputs)");
    check(enter(c), "fmi2EnterInitializationMode");
    check(exit_init(c), "fmi2ExitInitializationMode");
    for (long step = 0; step <= steps; step++) {
        if (step % every == 0 || step == steps) {
            if (n_o) check(get_real(c, o_vr, n_o, o_value), "fmi2GetReal");
            printf("%.17g", t);
            for (size_t k = 0; k < n_o; k++) printf(" %.17g", o_value[k]);
            printf("\n");
        }
        if (step == steps) break;
        for (size_t k = 0; k < n_r; k++) input[k] = r_a[k] + r_b[k] * t;
        if (n_r) check(set_real(c, r_vr, n_r, input), "fmi2SetReal (inputs)");
        check(do_step(c, t, h, 1), "fmi2DoStep");
        t = (double)(step + 1) * h;
    }
    check(terminate(c), "fmi2Terminate");
    free_instance(c);
    return 0;
}
