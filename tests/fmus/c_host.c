/* Minimal FMI 2.0 co-simulation host for tests/fmus/test_c_host.py.
 *
 * usage: c_host SO RESOURCES_URI GUID H STEPS IN_VRS OUT_VRS NAN_VR [STARTS WHEN] < inputs
 *   IN_VRS, OUT_VRS: comma-separated Real value references, or "-" for none
 *   inputs (stdin):  STEPS rows of one value per IN_VRS entry, set before each step
 *   NAN_VR:          Real input set to NaN after the run, or "-" for none
 *   STARTS:          comma-separated VR=VALUE Real start values, set in one fmi2SetReal
 *   WHEN:            "before" fmi2SetupExperiment (right after fmi2Instantiate, the order of
 *                    the Reference FMUs' fmusim) or "after" it (fmpy's order)
 * prints "call <function> <status>" for every FMI call, "log <status> <category> <message>"
 * for every logger callback, "out <vr> <value>" for the outputs after STEPS steps and "freed"
 * after fmi2FreeInstance, then returns normally from main (the C exit handlers run; the
 * wrapper binary is patched against pythonfmu 0.7.0's double release at exit, docs/fmus.md).
 * With STARTS it also prints "row <time> <value>..." of OUT_VRS after the initialization and
 * after every step.
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *Comp;
typedef unsigned int VR;
typedef struct {
    void (*logger)(void *, const char *, int, const char *, const char *, ...);
    void *(*allocate)(size_t, size_t);
    void (*release)(void *);
    void (*step_finished)(void *, int);
    void *env;
} Callbacks;

static void logger(void *env, const char *name, int status, const char *category,
                   const char *message, ...) {
    va_list args;
    (void)env;
    (void)name;
    va_start(args, message);
    printf("log %d %s ", status, category ? category : "-");
    vprintf(message, args);
    printf("\n");
    va_end(args);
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

static size_t parse_starts(char *list, VR *vrs, double *values, size_t max) {
    size_t n = 0;
    for (char *tok = strtok(list, ","); tok && n < max; tok = strtok(NULL, ",")) {
        char *eq = strchr(tok, '=');
        if (!eq) return 0;
        vrs[n] = (VR)strtoul(tok, NULL, 10);
        values[n++] = strtod(eq + 1, NULL);
    }
    return n;
}

typedef int (*GetReal)(Comp, const VR *, size_t, double *);

static void print_row(GetReal get_real, Comp c, double t, const VR *out, size_t n_out) {
    double y[64];
    int status = get_real(c, out, n_out, y);
    if (status != 0) printf("call fmi2GetReal(row) %d\n", status);
    printf("row %.17g", t);
    for (size_t i = 0; i < n_out; i++) printf(" %.17g", y[i]);
    printf("\n");
}

int main(int argc, char **argv) {
    enum { MAX_VRS = 64 };
    VR in[MAX_VRS], out[MAX_VRS], start_vrs[MAX_VRS];
    double u[MAX_VRS], y[MAX_VRS], start_values[MAX_VRS];
    if (argc != 9 && argc != 11) {
        printf("usage: %s SO URI GUID H STEPS IN_VRS OUT_VRS NAN_VR [STARTS WHEN]\n", argv[0]);
        return 1;
    }
    double h = strtod(argv[4], NULL);
    long steps = strtol(argv[5], NULL, 10);
    size_t n_in = parse_vrs(argv[6], in, MAX_VRS), n_out = parse_vrs(argv[7], out, MAX_VRS);
    size_t n_start = 0;
    int before = 0;
    if (argc == 11) {
        n_start = parse_starts(argv[9], start_vrs, start_values, MAX_VRS);
        before = strcmp(argv[10], "before") == 0;
        if (n_start == 0 || (!before && strcmp(argv[10], "after") != 0)) {
            printf("STARTS must be VR=VALUE,... and WHEN before or after\n");
            return 1;
        }
    }
    void *lib = dlopen(argv[1], RTLD_NOW);
    if (!lib) {
        printf("dlopen: %s\n", dlerror());
        return 1;
    }
    Comp (*instantiate)(const char *, int, const char *, const char *, const Callbacks *, int,
                        int) = sym(lib, "fmi2Instantiate");
    int (*setup)(Comp, int, double, double, int, double) = sym(lib, "fmi2SetupExperiment");
    int (*enter)(Comp) = sym(lib, "fmi2EnterInitializationMode");
    int (*leave)(Comp) = sym(lib, "fmi2ExitInitializationMode");
    int (*do_step)(Comp, double, double, int) = sym(lib, "fmi2DoStep");
    GetReal get_real = sym(lib, "fmi2GetReal");
    int (*set_real)(Comp, const VR *, size_t, const double *) = sym(lib, "fmi2SetReal");
    int (*terminate)(Comp) = sym(lib, "fmi2Terminate");
    void (*free_instance)(Comp) = sym(lib, "fmi2FreeInstance");

    Callbacks cb = {logger, calloc, free, NULL, NULL};
    Comp c = instantiate("chost", 1 /* fmi2CoSimulation */, argv[3], argv[2], &cb, 0, 1);
    if (!c) {
        printf("fmi2Instantiate failed\n");
        return 1;
    }
    if (n_start && before)
        printf("call fmi2SetReal(start) %d\n", set_real(c, start_vrs, n_start, start_values));
    printf("call fmi2SetupExperiment %d\n", setup(c, 0, 0.0, 0.0, 0, 0.0));
    if (n_start && !before)
        printf("call fmi2SetReal(start) %d\n", set_real(c, start_vrs, n_start, start_values));
    printf("call fmi2EnterInitializationMode %d\n", enter(c));
    printf("call fmi2ExitInitializationMode %d\n", leave(c));
    if (n_start) print_row(get_real, c, 0.0, out, n_out);
    for (long k = 0; k < steps; k++) {
        for (size_t i = 0; i < n_in; i++)
            if (scanf("%lf", &u[i]) != 1) {
                printf("missing input at step %ld\n", k);
                return 1;
            }
        if (n_in) printf("call fmi2SetReal %d\n", set_real(c, in, n_in, u));
        printf("call fmi2DoStep %d\n", do_step(c, (double)k * h, h, 1));
        if (n_start) print_row(get_real, c, (double)(k + 1) * h, out, n_out);
    }
    printf("call fmi2GetReal %d\n", get_real(c, out, n_out, y));
    for (size_t i = 0; i < n_out; i++) printf("out %u %.17g\n", out[i], y[i]);
    if (strcmp(argv[8], "-") != 0) {
        VR bad = (VR)strtoul(argv[8], NULL, 10);
        double nan_value = NAN;
        printf("call fmi2SetReal(nan) %d\n", set_real(c, &bad, 1, &nan_value));
        printf("call fmi2DoStep(after-nan) %d\n", do_step(c, (double)steps * h, h, 1));
    }
    printf("call fmi2Terminate %d\n", terminate(c));
    free_instance(c);
    printf("freed\n");
    return 0;
}
