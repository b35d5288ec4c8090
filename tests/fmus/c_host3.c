/* Minimal FMI 3.0 co-simulation host for tests/fmus/test_c_host.py (FMI 3 of c_host.c).
 *
 * usage: c_host3 SO RESOURCE_PATH TOKEN H STEPS IN_VRS OUT_VRS NAN_VR < inputs
 *   RESOURCE_PATH:   the FMU's resources folder, ending in '/'
 *   IN_VRS, OUT_VRS: comma-separated Float64 value references, or "-" for none
 *   inputs (stdin):  STEPS rows of one value per IN_VRS entry, set before each step
 *   NAN_VR:          Float64 input set to NaN after the run, or "-" for none
 * prints "call <function> <status>" for every FMI call, "log <status> <category> <message>"
 * for every logger callback, "out <vr> <value>" for the outputs after STEPS steps and "freed"
 * after fmi3FreeInstance, then returns normally from main. The FMI 3.0 types are declared
 * here (no headers needed), as the standard's fmi3PlatformTypes.h defines them.
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *Inst;
typedef unsigned int VR;
typedef void (*LogMessage)(void *env, int status, const char *category, const char *message);

static void logger(void *env, int status, const char *category, const char *message) {
    (void)env;
    printf("log %d %s %s\n", status, category && *category ? category : "-", message);
}

static size_t parse_vrs(char *list, VR *vrs, size_t max) {
    size_t n = 0;
    if (strcmp(list, "-") == 0) return 0;
    for (char *tok = strtok(list, ","); tok && n < max; tok = strtok(NULL, ","))
        vrs[n++] = (VR)strtoul(tok, NULL, 10);
    return n;
}

static void *sym(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) {
        printf("dlsym %s: %s\n", name, dlerror());
        exit(1);
    }
    return f;
}

int main(int argc, char **argv) {
    enum { MAX_VRS = 64 };
    VR in[MAX_VRS], out[MAX_VRS];
    double u[MAX_VRS], y[MAX_VRS];
    if (argc != 9) {
        printf("usage: %s SO RESOURCE_PATH TOKEN H STEPS IN_VRS OUT_VRS NAN_VR\n", argv[0]);
        return 1;
    }
    double h = strtod(argv[4], NULL);
    long steps = strtol(argv[5], NULL, 10);
    size_t n_in = parse_vrs(argv[6], in, MAX_VRS), n_out = parse_vrs(argv[7], out, MAX_VRS);
    void *lib = dlopen(argv[1], RTLD_NOW);
    if (!lib) {
        printf("dlopen: %s\n", dlerror());
        return 1;
    }
    Inst (*instantiate)(const char *, const char *, const char *, bool, bool, bool, bool,
                        const VR *, size_t, void *, LogMessage, void *) =
        sym(lib, "fmi3InstantiateCoSimulation");
    int (*enter)(Inst, bool, double, double, bool, double) =
        sym(lib, "fmi3EnterInitializationMode");
    int (*leave)(Inst) = sym(lib, "fmi3ExitInitializationMode");
    int (*do_step)(Inst, double, double, bool, bool *, bool *, bool *, double *) =
        sym(lib, "fmi3DoStep");
    int (*get_f64)(Inst, const VR *, size_t, double *, size_t) = sym(lib, "fmi3GetFloat64");
    int (*set_f64)(Inst, const VR *, size_t, const double *, size_t) =
        sym(lib, "fmi3SetFloat64");
    int (*terminate)(Inst) = sym(lib, "fmi3Terminate");
    void (*free_instance)(Inst) = sym(lib, "fmi3FreeInstance");

    Inst c = instantiate("chost3", argv[3], argv[2], false, true, false, false, NULL, 0, NULL,
                         logger, NULL);
    if (!c) {
        printf("fmi3InstantiateCoSimulation failed\n");
        return 1;
    }
    printf("call fmi3EnterInitializationMode %d\n", enter(c, false, 0.0, 0.0, false, 0.0));
    printf("call fmi3ExitInitializationMode %d\n", leave(c));
    /* pythonfmu3 0.3.4 never writes eventHandlingNeeded and earlyReturn: initialise them */
    bool event = false, stop = false, early = false;
    double last = 0.0;
    for (long k = 0; k < steps; k++) {
        for (size_t i = 0; i < n_in; i++)
            if (scanf("%lf", &u[i]) != 1) {
                printf("missing input at step %ld\n", k);
                return 1;
            }
        if (n_in) printf("call fmi3SetFloat64 %d\n", set_f64(c, in, n_in, u, n_in));
        printf("call fmi3DoStep %d\n",
               do_step(c, (double)k * h, h, true, &event, &stop, &early, &last));
    }
    printf("call fmi3GetFloat64 %d\n", get_f64(c, out, n_out, y, n_out));
    for (size_t i = 0; i < n_out; i++) printf("out %u %.17g\n", out[i], y[i]);
    if (strcmp(argv[8], "-") != 0) {
        VR bad = (VR)strtoul(argv[8], NULL, 10);
        double nan_value = NAN;
        printf("call fmi3SetFloat64(nan) %d\n", set_f64(c, &bad, 1, &nan_value, 1));
        printf("call fmi3DoStep(after-nan) %d\n",
               do_step(c, (double)steps * h, h, true, &event, &stop, &early, &last));
    }
    printf("call fmi3Terminate %d\n", terminate(c));
    free_instance(c);
    printf("freed\n");
    return 0;
}
