/*
 * fmi_host.c -- a minimal FMI 2.0 Co-Simulation host in C, linking no Python (the tests compile it).
 *
 *   fmi_host BINARY GUID RESOURCE_URI STEP NSTEPS "vr=value,..." "vr,..." ["vr=value,..."]
 *
 * Loads BINARY with dlopen, instantiates it twice (both instances alive at once), sets the
 * parameters (last argument) in initialisation mode, then NSTEPS times sets the inputs and calls
 * fmi2DoStep on each instance; prints each instance's outputs as "instance K: v1 v2 ..." (%.17g),
 * then frees both. Log messages go to stderr as "LOG <instance> <status> <category>: <message>".
 * Exit code: 0 ok, 2 usage, 3 load, 4 instantiate returned NULL, 5 a call failed.
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define MAX_VARS 64

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env;
    char text[8192];
    va_list ap;
    va_start(ap, message);
    vsnprintf(text, sizeof text, message, ap);
    va_end(ap);
    fprintf(stderr, "LOG %s %d %s: %s\n", name, (int)status, category ? category : "", text);
}

/* "1=2.5,3=0" -> vrs, values; "1,3" (values NULL) -> vrs. Returns the count. */
static size_t parse(const char *spec, fmi2ValueReference *vrs, fmi2Real *values) {
    size_t n = 0;
    char *copy = strdup(spec), *save = NULL;
    for (char *tok = strtok_r(copy, ",", &save); tok != NULL && n < MAX_VARS; tok = strtok_r(NULL, ",", &save)) {
        char *eq = strchr(tok, '=');
        vrs[n] = (fmi2ValueReference)strtoul(tok, NULL, 10);
        if (values != NULL) values[n] = eq ? strtod(eq + 1, NULL) : 0.0;
        n++;
    }
    free(copy);
    return n;
}

#define LOAD(name)                                                                \
    fmi2##name##TYPE *name = (fmi2##name##TYPE *)dlsym(lib, "fmi2" #name);        \
    if (name == NULL) {                                                           \
        fprintf(stderr, "missing symbol fmi2" #name "\n");                        \
        return 3;                                                                 \
    }
#define CHECK(call)                                                               \
    if ((call) > fmi2Warning) {                                                   \
        fprintf(stderr, "call failed: %s\n", #call);                              \
        return 5;                                                                 \
    }

int main(int argc, char **argv) {
    if (argc < 8) {
        fprintf(stderr, "usage: %s BINARY GUID RESOURCE_URI STEP NSTEPS INPUTS OUTPUTS [PARAMETERS]\n", argv[0]);
        return 2;
    }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        fprintf(stderr, "dlopen failed: %s\n", dlerror());
        return 3;
    }
    LOAD(Instantiate) LOAD(SetupExperiment) LOAD(EnterInitializationMode) LOAD(ExitInitializationMode)
    LOAD(SetReal) LOAD(GetReal) LOAD(DoStep) LOAD(Terminate) LOAD(FreeInstance)

    double h = strtod(argv[4], NULL);
    long nsteps = strtol(argv[5], NULL, 10);
    fmi2ValueReference in_vr[MAX_VARS], out_vr[MAX_VARS], par_vr[MAX_VARS];
    fmi2Real in_v[MAX_VARS], out_v[MAX_VARS], par_v[MAX_VARS];
    size_t n_in = parse(argv[6], in_vr, in_v), n_out = parse(argv[7], out_vr, NULL);
    size_t n_par = argc > 8 ? parse(argv[8], par_vr, par_v) : 0;

    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c[2];
    for (int k = 0; k < 2; k++) {
        char name[32];
        snprintf(name, sizeof name, "c_host_%d", k);
        c[k] = Instantiate(name, fmi2CoSimulation, argv[2], argv[3], &callbacks, fmi2False, fmi2True);
        if (c[k] == NULL) {
            fprintf(stderr, "fmi2Instantiate returned NULL\n");
            return 4;
        }
        CHECK(SetupExperiment(c[k], fmi2False, 0.0, 0.0, fmi2False, 0.0))
        CHECK(EnterInitializationMode(c[k]))
        if (n_par) CHECK(SetReal(c[k], par_vr, n_par, par_v))
        if (n_in) CHECK(SetReal(c[k], in_vr, n_in, in_v))
        CHECK(ExitInitializationMode(c[k]))
    }
    for (long i = 0; i < nsteps; i++) {
        for (int k = 0; k < 2; k++) {
            if (n_in) CHECK(SetReal(c[k], in_vr, n_in, in_v))
            CHECK(DoStep(c[k], i * h, h, fmi2True))
        }
    }
    for (int k = 0; k < 2; k++) {
        CHECK(GetReal(c[k], out_vr, n_out, out_v))
        printf("instance %d:", k);
        for (size_t j = 0; j < n_out; j++) printf(" %.17g", out_v[j]);
        printf("\n");
        CHECK(Terminate(c[k]))
        FreeInstance(c[k]);
    }
    return 0;
}
