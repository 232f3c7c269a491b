/* fmi2_loader.c - the FMU binary `binaries/linux64/<modelIdentifier>.so` of our FMI 2.0 export library.
 *
 * It does not link libpython, so any host can dlopen it (RTLD_LOCAL or RTLD_GLOBAL). On the first
 * fmi2Instantiate it
 *   1. uses the Python runtime already in the process (a Python host such as fmpy or libcosimpy)
 *      if its version is the one the FMU was built with; otherwise loads the libpython that
 *      `harness build` recorded in resources/fmi2_python.cfg with RTLD_GLOBAL, so that numpy's
 *      extension modules (which do not link libpython) find its symbols in any host;
 *   2. loads fmi2_python.so from its own folder (the bridge into the slave class) and forwards
 *      every FMI call to it.
 * A missing or unusable runtime is an fmi2Instantiate that returns NULL with a logged message
 * naming the file, never a crash. The first load is serialised within the FMU (a mutex) and across
 * all FMUs of this build (a lock on the recorded libpython), so hosts may instantiate from threads. Neither library registers an exit handler or a destructor, and
 * the bridge is marked RTLD_NODELETE (the interpreter may hold pointers into it), so nothing of
 * ours runs when the host unloads the FMU or exits.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <unistd.h>

#include "fmi2Functions.h"

#define EXPORT __attribute__((visibility("default")))
#define BRIDGE_NAME "fmi2_python.so"
#define CONFIG_NAME "fmi2_python.cfg"

/* Every forwarded function: X(name) for fmi2<name> / fmi2py_<name> with type fmi2<name>TYPE. */
#define BRIDGE_FUNCTIONS(X)                                                                             \
    X(Instantiate) X(FreeInstance) X(SetDebugLogging) X(SetupExperiment) X(EnterInitializationMode)    \
    X(ExitInitializationMode) X(Terminate) X(Reset) X(GetReal) X(GetInteger) X(GetBoolean) X(GetString) \
    X(SetReal) X(SetInteger) X(SetBoolean) X(SetString) X(GetFMUstate) X(SetFMUstate) X(FreeFMUstate)  \
    X(SerializedFMUstateSize) X(SerializeFMUstate) X(DeSerializeFMUstate) X(GetDirectionalDerivative)  \
    X(SetRealInputDerivatives) X(GetRealOutputDerivatives) X(DoStep) X(CancelStep) X(GetStatus)        \
    X(GetRealStatus) X(GetIntegerStatus) X(GetBooleanStatus) X(GetStringStatus)

typedef int bridge_init_t(const char *resources, char *err, size_t errlen);

static struct {
    bridge_init_t *init;
#define DECLARE(name) fmi2##name##TYPE *name;
    BRIDGE_FUNCTIONS(DECLARE)
#undef DECLARE
} bridge;
static int bridge_ready;
static pthread_mutex_t load_lock = PTHREAD_MUTEX_INITIALIZER;

static void host_log(const fmi2CallbackFunctions *f, fmi2String name, const char *fmt, ...) {
    char text[4096];
    va_list args;
    va_start(args, fmt);
    vsnprintf(text, sizeof text, fmt, args);
    va_end(args);
    if (f && f->logger) f->logger(f->componentEnvironment, name, fmi2Error, "logStatusError", "%s", text);
    else fprintf(stderr, "[fmi2Error] %s: %s\n", name ? name : "", text);
}

/* file:///a%20b/resources (or file:/..., or a plain path) -> /a b/resources. */
static int resource_path(const char *uri, char *out, size_t len) {
    if (!uri) return -1;
    const char *p = uri;
    if (strncmp(p, "file://", 7) == 0) {
        p += 7;
        if (strncmp(p, "localhost/", 10) == 0) p += 9;
    } else if (strncmp(p, "file:", 5) == 0) {
        p += 5;
    }
    size_t n = 0;
    for (; *p && n + 1 < len; ++p) {
        if (p[0] == '%' && p[1] && p[2]) {
            char hex[3] = {p[1], p[2], 0};
            char *end;
            long v = strtol(hex, &end, 16);
            if (*end == '\0') {
                out[n++] = (char)v;
                p += 2;
                continue;
            }
        }
        out[n++] = *p;
    }
    if (*p) return -1;
    while (n > 1 && out[n - 1] == '/') --n;
    out[n] = '\0';
    return n ? 0 : -1;
}

/* The value of `key=` in resources/fmi2_python.cfg, or "" when absent. */
static int config_value(const char *resources, const char *key, char *out, size_t len) {
    char path[PATH_MAX];
    snprintf(path, sizeof path, "%s/%s", resources, CONFIG_NAME);
    FILE *f = fopen(path, "r");
    if (!f) return -1;
    char line[8192];
    size_t klen = strlen(key);
    out[0] = '\0';
    while (fgets(line, sizeof line, f)) {
        line[strcspn(line, "\r\n")] = '\0';
        if (strncmp(line, key, klen) == 0 && line[klen] == '=') {
            snprintf(out, len, "%s", line + klen + 1);
            break;
        }
    }
    fclose(f);
    return 0;
}

/* Make a Python runtime of the recorded version visible in the global scope. */
static int ensure_python(const char *resources, char *err, size_t errlen) {
    char version[64], libpython[PATH_MAX];
    if (config_value(resources, "version", version, sizeof version) != 0 || !version[0]) {
        snprintf(err, errlen, "cannot read %s/%s (written by harness build)", resources, CONFIG_NAME);
        return -1;
    }
    const char *(*get_version)(void) = (const char *(*)(void))dlsym(RTLD_DEFAULT, "Py_GetVersion");
    if (get_version) { /* the host runs Python already: it must be the same minor version */
        const char *running = get_version();
        size_t n = strlen(version);
        if (strncmp(running, version, n) != 0 || running[n] != '.') {
            snprintf(err, errlen, "this FMU embeds Python %s, but the host process runs Python %.20s", version,
                     running);
            return -1;
        }
        return 0;
    }
    config_value(resources, "libpython", libpython, sizeof libpython);
    if (!libpython[0]) {
        snprintf(err, errlen, "the FMU was built with a Python that has no shared libpython (see %s/%s): "
                 "it runs only in a Python %s host", resources, CONFIG_NAME, version);
        return -1;
    }
    if (!dlopen(libpython, RTLD_NOW | RTLD_GLOBAL | RTLD_NODELETE)) {
        snprintf(err, errlen, "cannot load the Python runtime recorded at build time (%s): the FMU was "
                 "built on another machine or that Python was moved; rebuild the FMUs there", dlerror());
        return -1;
    }
    return 0;
}

/* Each FMU carries its own copy of this library, so load_lock serialises the instances of one
 * FMU only. The interpreter start is serialised across every FMU built with this Python by a lock
 * on the recorded libpython (one file for all of them); closing the descriptor releases it.
 * -1: nothing to lock (no libpython recorded: a Python host, whose interpreter already runs). */
static int start_lock(const char *resources) {
    char libpython[PATH_MAX];
    if (config_value(resources, "libpython", libpython, sizeof libpython) != 0 || !libpython[0]) return -1;
    int fd = open(libpython, O_RDONLY | O_CLOEXEC);
    if (fd >= 0)
        while (flock(fd, LOCK_EX) != 0 && errno == EINTR) {
        }
    return fd;
}

static int load_bridge(const char *resources, char *err, size_t errlen) {
    if (bridge_ready) return 0;
    if (ensure_python(resources, err, errlen) != 0) return -1;
    Dl_info self;
    if (!dladdr((void *)&load_bridge, &self) || !self.dli_fname) {
        snprintf(err, errlen, "cannot locate the FMU binary itself (dladdr)");
        return -1;
    }
    char path[PATH_MAX];
    snprintf(path, sizeof path, "%s", self.dli_fname);
    char *slash = strrchr(path, '/');
    if (slash) snprintf(slash + 1, sizeof path - (size_t)(slash + 1 - path), "%s", BRIDGE_NAME);
    else snprintf(path, sizeof path, "%s", BRIDGE_NAME);
    void *handle = dlopen(path, RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE);
    if (!handle) {
        snprintf(err, errlen, "cannot load %s: %s", path, dlerror());
        return -1;
    }
    bridge.init = (bridge_init_t *)dlsym(handle, "fmi2py_init");
    if (!bridge.init) {
        snprintf(err, errlen, "%s has no fmi2py_init", path);
        return -1;
    }
#define RESOLVE(name)                                                                  \
    bridge.name = (fmi2##name##TYPE *)dlsym(handle, "fmi2py_" #name);                 \
    if (!bridge.name) {                                                                \
        snprintf(err, errlen, "%s has no fmi2py_" #name, path);                        \
        return -1;                                                                     \
    }
    BRIDGE_FUNCTIONS(RESOLVE)
#undef RESOLVE
    if (bridge.init(resources, err, errlen) != 0) return -1;
    bridge_ready = 1;
    return 0;
}

/* ------------------------------------------------------------------------------- FMI 2.0 API */
EXPORT const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
EXPORT const char *fmi2GetVersion(void) { return fmi2Version; }

EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                     fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                                     fmi2Boolean visible, fmi2Boolean loggingOn) {
    char resources[PATH_MAX], err[4096];
    if (resource_path(fmuResourceLocation, resources, sizeof resources) != 0) {
        host_log(functions, instanceName, "fmi2Instantiate: unusable fmuResourceLocation '%s'",
                 fmuResourceLocation ? fmuResourceLocation : "(null)");
        return NULL;
    }
    pthread_mutex_lock(&load_lock);
    int lock = bridge_ready ? -1 : start_lock(resources);
    int rc = load_bridge(resources, err, sizeof err);
    if (lock >= 0) close(lock);
    pthread_mutex_unlock(&load_lock);
    if (rc != 0) {
        host_log(functions, instanceName, "fmi2Instantiate: %s", err);
        return NULL;
    }
    return bridge.Instantiate(instanceName, fmuType, fmuGUID, resources, functions, visible, loggingOn);
}

/* Calls made before a successful fmi2Instantiate have no instance: fmi2Error. */
#define READY_OR(value) if (!bridge_ready || !c) return value

EXPORT void fmi2FreeInstance(fmi2Component c) {
    if (bridge_ready && c) bridge.FreeInstance(c);
}

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    READY_OR(fmi2Error);
    return bridge.SetDebugLogging(c, on, n, cats);
}

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol, fmi2Real start,
                                      fmi2Boolean stopDefined, fmi2Real stop) {
    READY_OR(fmi2Error);
    return bridge.SetupExperiment(c, tolDefined, tol, start, stopDefined, stop);
}

/* The calls that take the instance alone. */
#define INSTANCE_CALL(name)                         \
    EXPORT fmi2Status fmi2##name(fmi2Component c) { \
        READY_OR(fmi2Error);                        \
        return bridge.name(c);                      \
    }
INSTANCE_CALL(EnterInitializationMode)
INSTANCE_CALL(ExitInitializationMode)
INSTANCE_CALL(Terminate)
INSTANCE_CALL(Reset)
INSTANCE_CALL(CancelStep)

#define VALUE_ACCESS(Kind, ctype)                                                                        \
    EXPORT fmi2Status fmi2Get##Kind(fmi2Component c, const fmi2ValueReference vr[], size_t n, ctype v[]) {  \
        READY_OR(fmi2Error);                                                                             \
        return bridge.Get##Kind(c, vr, n, v);                                                            \
    }                                                                                                    \
    EXPORT fmi2Status fmi2Set##Kind(fmi2Component c, const fmi2ValueReference vr[], size_t n,             \
                                    const ctype v[]) {                                                   \
        READY_OR(fmi2Error);                                                                             \
        return bridge.Set##Kind(c, vr, n, v);                                                            \
    }
VALUE_ACCESS(Real, fmi2Real)
VALUE_ACCESS(Integer, fmi2Integer)
VALUE_ACCESS(Boolean, fmi2Boolean)
VALUE_ACCESS(String, fmi2String)

EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    READY_OR(fmi2Error);
    return bridge.GetFMUstate(c, s);
}

EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    READY_OR(fmi2Error);
    return bridge.SetFMUstate(c, s);
}

EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    READY_OR(fmi2Error);
    return bridge.FreeFMUstate(c, s);
}

EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size) {
    READY_OR(fmi2Error);
    return bridge.SerializedFMUstateSize(c, s, size);
}

EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte out[], size_t size) {
    READY_OR(fmi2Error);
    return bridge.SerializeFMUstate(c, s, out, size);
}

EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte in[], size_t size, fmi2FMUstate *s) {
    READY_OR(fmi2Error);
    return bridge.DeSerializeFMUstate(c, in, size, s);
}

EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                               const fmi2ValueReference z[], size_t nz, const fmi2Real dv[],
                                               fmi2Real dz[]) {
    READY_OR(fmi2Error);
    return bridge.GetDirectionalDerivative(c, u, nu, z, nz, dv, dz);
}

EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                              const fmi2Integer order[], const fmi2Real v[]) {
    READY_OR(fmi2Error);
    return bridge.SetRealInputDerivatives(c, vr, n, order, v);
}

EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                               const fmi2Integer order[], fmi2Real v[]) {
    READY_OR(fmi2Error);
    return bridge.GetRealOutputDerivatives(c, vr, n, order, v);
}

EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    READY_OR(fmi2Error);
    return bridge.DoStep(c, t, h, noSetPrior);
}

#define STATUS_ACCESS(Kind, ctype)                                                                       \
    EXPORT fmi2Status fmi2Get##Kind##Status(fmi2Component c, const fmi2StatusKind s, ctype *v) {            \
        READY_OR(fmi2Error);                                                                             \
        return bridge.Get##Kind##Status(c, s, v);                                                        \
    }
STATUS_ACCESS(, fmi2Status)
STATUS_ACCESS(Real, fmi2Real)
STATUS_ACCESS(Integer, fmi2Integer)
STATUS_ACCESS(Boolean, fmi2Boolean)
STATUS_ACCESS(String, fmi2String)
