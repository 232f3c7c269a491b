/*
 * fmi2_embed: an FMI 2.0 host that embeds CPython itself (links libpython, Py_Initialize), runs an
 * FMU a few steps, finalises its interpreter (Py_FinalizeEx) and then calls the FMU again, as a
 * host's cleanup at exit does when its Python is already gone.
 *
 * Usage: fmi2_embed <unzipped_fmu_dir> <model_identifier> <guid> <n_steps> [--keep]
 *   --keep   do not finalise: the calls after the steps see a live interpreter (the control run)
 *
 * Output on stdout: "step <k> ok" per step, then one line "<call> <status>" per FMI call made after
 * the finalisation (status as an integer, 3 = fmi2Error), "fmi2FreeInstance returned",
 * "fmi2Instantiate <null|instance>", and "done". Exit 0 when every call returned; a crash is a signal.
 */
#define _GNU_SOURCE
#include <Python.h>
#include <dlfcn.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env;
    (void)instance;
    fprintf(stderr, "[%d] %s: %s\n", (int)status, category ? category : "", message ? message : "");
}

#define LOAD(type, name) type *name = (type *)dlsym(lib, #name)

int main(int argc, char **argv) {
    if (argc < 5) {
        fprintf(stderr, "usage: fmi2_embed <dir> <model_identifier> <guid> <n_steps> [--keep]\n");
        return 2;
    }
    int keep = argc > 5 && strcmp(argv[5], "--keep") == 0;
    char lib_path[PATH_MAX + 64], uri[PATH_MAX + 64];
    snprintf(lib_path, sizeof lib_path, "%s/binaries/linux64/%s.so", argv[1], argv[2]);
    snprintf(uri, sizeof uri, "file://%s/resources", argv[1]);
    Py_Initialize(); /* the host's own interpreter (PYTHONPATH from the environment finds numpy) */
    void *lib = dlopen(lib_path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "dlopen failed: %s\n", dlerror());
        return 3;
    }
    LOAD(fmi2InstantiateTYPE, fmi2Instantiate);
    LOAD(fmi2FreeInstanceTYPE, fmi2FreeInstance);
    LOAD(fmi2SetDebugLoggingTYPE, fmi2SetDebugLogging);
    LOAD(fmi2SetupExperimentTYPE, fmi2SetupExperiment);
    LOAD(fmi2EnterInitializationModeTYPE, fmi2EnterInitializationMode);
    LOAD(fmi2ExitInitializationModeTYPE, fmi2ExitInitializationMode);
    LOAD(fmi2TerminateTYPE, fmi2Terminate);
    LOAD(fmi2ResetTYPE, fmi2Reset);
    LOAD(fmi2GetRealTYPE, fmi2GetReal);
    LOAD(fmi2SetRealTYPE, fmi2SetReal);
    LOAD(fmi2GetIntegerTYPE, fmi2GetInteger);
    LOAD(fmi2GetBooleanTYPE, fmi2GetBoolean);
    LOAD(fmi2GetStringTYPE, fmi2GetString);
    LOAD(fmi2GetFMUstateTYPE, fmi2GetFMUstate);
    LOAD(fmi2SetFMUstateTYPE, fmi2SetFMUstate);
    LOAD(fmi2DoStepTYPE, fmi2DoStep);
    LOAD(fmi2CancelStepTYPE, fmi2CancelStep);
    LOAD(fmi2GetStatusTYPE, fmi2GetStatus);
    LOAD(fmi2GetRealStatusTYPE, fmi2GetRealStatus);
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c = fmi2Instantiate("embed", fmi2CoSimulation, argv[3], uri, &callbacks, fmi2False, fmi2False);
    if (!c) {
        fprintf(stderr, "fmi2Instantiate returned NULL\n");
        return 5;
    }
    if (fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) > fmi2Warning ||
        fmi2EnterInitializationMode(c) > fmi2Warning || fmi2ExitInitializationMode(c) > fmi2Warning) {
        fprintf(stderr, "initialisation failed\n");
        return 8;
    }
    long n = strtol(argv[4], NULL, 10);
    for (long k = 0; k < n; ++k) {
        fmi2Status s = fmi2DoStep(c, 1e-3 * (double)k, 1e-3, fmi2True);
        printf("step %ld %s\n", k, s <= fmi2Warning ? "ok" : "failed");
    }
    fflush(stdout);
    /* the thread state of Py_Initialize still holds the GIL here, as in any embedding host */
    if (!keep && Py_FinalizeEx() != 0) fprintf(stderr, "Py_FinalizeEx reported an error\n");
    fmi2ValueReference vr[1] = {0};
    fmi2Real r[1];
    fmi2Integer i[1];
    fmi2Boolean b[1];
    fmi2String str[1];
    fmi2FMUstate state = NULL;
    fmi2Status st;
    fmi2Real rs;
    const fmi2String categories[1] = {"logAll"};
    printf("fmi2GetReal %d\n", (int)fmi2GetReal(c, vr, 1, r));
    printf("fmi2SetReal %d\n", (int)fmi2SetReal(c, vr, 0, r));
    printf("fmi2GetInteger %d\n", (int)fmi2GetInteger(c, vr, 0, i));
    printf("fmi2GetBoolean %d\n", (int)fmi2GetBoolean(c, vr, 0, b));
    printf("fmi2GetString %d\n", (int)fmi2GetString(c, vr, 0, str));
    printf("fmi2SetDebugLogging %d\n", (int)fmi2SetDebugLogging(c, fmi2True, 1, categories));
    printf("fmi2GetStatus %d\n", (int)fmi2GetStatus(c, fmi2DoStepStatus, &st));
    printf("fmi2GetRealStatus %d\n", (int)fmi2GetRealStatus(c, fmi2LastSuccessfulTime, &rs));
    printf("fmi2CancelStep %d\n", (int)fmi2CancelStep(c));
    printf("fmi2GetFMUstate %d\n", (int)fmi2GetFMUstate(c, &state));
    if (keep) printf("fmi2SetFMUstate %d\n", (int)fmi2SetFMUstate(c, state));
    else printf("fmi2SetFMUstate %d\n", (int)fmi2SetFMUstate(c, NULL));
    printf("fmi2DoStep %d\n", (int)fmi2DoStep(c, 1.0, 1e-3, fmi2True));
    printf("fmi2Terminate %d\n", (int)fmi2Terminate(c));
    printf("fmi2Reset %d\n", (int)fmi2Reset(c));
    fflush(stdout);
    fmi2FreeInstance(c);
    printf("fmi2FreeInstance returned\n");
    fmi2Component again = fmi2Instantiate("again", fmi2CoSimulation, argv[3], uri, &callbacks, fmi2False,
                                          fmi2False);
    printf("fmi2Instantiate %s\n", again ? "instance" : "null");
    printf("done\n");
    fflush(stdout);
    return 0;
}
