/* fmi2_loader.c - the FMU binary `binaries/linux64/<modelIdentifier>.so` of our FMI 2.0 export library.
 *
 * It does not link libpython, so any host can dlopen it (RTLD_LOCAL or RTLD_GLOBAL). On the first
 * fmi2Instantiate it
 *   1. uses the Python runtime already in the process (a Python host such as fmpy or libcosimpy,
 *      or one another FMU started) if its version is supported; otherwise chooses an interpreter
 *      in the order of fmi2_runtime.h ($STEWART_FMU_PYTHON, the build's interpreter, python3 /
 *      python3.X on PATH) and loads its libpython with RTLD_GLOBAL, so that numpy's extension
 *      modules (which do not link libpython) find its symbols in any host;
 *   2. loads the bridge of that version, fmi2_python3<minor>.so from its own folder (one per
 *      supported CPython, `harness build` compiles them), and forwards every FMI call to it;
 *      with fmi2OK and category logPythonRuntime (while logging is on) it says which interpreter
 *      runs and why.
 * A missing or unusable runtime, or an unsupported version, is an fmi2Instantiate that returns
 * NULL with a logged one-line message, never a crash. The first load is serialised within the FMU
 * (a mutex) and across the FMUs that chose the same interpreter (a lock on its libpython), so hosts
 * may instantiate from threads. Every later call first checks that the interpreter is still alive
 * (Py_IsInitialized, and not Py_IsFinalizing / _Py_IsFinalizing): a host that calls in after its
 * Python has finalised gets fmi2Error (fmi2FreeInstance: nothing), and Python is not touched.
 * Neither library registers an exit handler or a destructor, and the bridge is marked
 * RTLD_NODELETE (the interpreter may hold pointers into it), so nothing of ours runs when the host
 * unloads the FMU or exits.
 */
#define _GNU_SOURCE
#if defined(__GNUC__) && !defined(__clang__) /* messages are cut at their buffer's size, by design */
#pragma GCC diagnostic ignored "-Wformat-truncation"
#endif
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
#include "fmi2_runtime.h"

#define EXPORT __attribute__((visibility("default")))

/* Every forwarded function: X(name) for fmi2<name> / fmi2py_<name> with type fmi2<name>TYPE. */
#define BRIDGE_FUNCTIONS(X)                                                                             \
    X(Instantiate) X(FreeInstance) X(SetDebugLogging) X(SetupExperiment) X(EnterInitializationMode)    \
    X(ExitInitializationMode) X(Terminate) X(Reset) X(GetReal) X(GetInteger) X(GetBoolean) X(GetString) \
    X(SetReal) X(SetInteger) X(SetBoolean) X(SetString) X(GetFMUstate) X(SetFMUstate) X(FreeFMUstate)  \
    X(SerializedFMUstateSize) X(SerializeFMUstate) X(DeSerializeFMUstate) X(GetDirectionalDerivative)  \
    X(SetRealInputDerivatives) X(GetRealOutputDerivatives) X(DoStep) X(CancelStep) X(GetStatus)        \
    X(GetRealStatus) X(GetIntegerStatus) X(GetBooleanStatus) X(GetStringStatus)

/* fmi2py_init(resources, runtime, ...): `runtime` is the chosen interpreter's probe answer, or NULL
 * when the process runs Python already. */
typedef int bridge_init_t(const char *resources, const char *runtime, char *err, size_t errlen);

static struct {
    bridge_init_t *init;
#define DECLARE(name) fmi2##name##TYPE *name;
    BRIDGE_FUNCTIONS(DECLARE)
#undef DECLARE
} bridge;
static int bridge_ready;
static fmi2_runtime runtime;            /* the interpreter chosen for a host without Python */
static const char *runtime_text;        /* runtime.text, or NULL: the process runs Python already */
static char runtime_note[PATH_MAX * 3]; /* which interpreter runs, and why (logPythonRuntime) */
static int start_lock = -1;             /* held on the chosen libpython while the interpreter starts */
static int (*py_is_initialized)(void), (*py_is_finalizing)(void);
static int open_bridge(const char *dir, int minor, const char *resources, char *path, size_t pathlen, char *err,
                       size_t errlen);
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

/* The folder of this binary (binaries/linux64 of the FMU), or -1. */
static int binary_dir(char *out, size_t len) {
    Dl_info self;
    if (!dladdr((void *)&binary_dir, &self) || !self.dli_fname) return -1;
    snprintf(out, len, "%s", self.dli_fname);
    char *slash = strrchr(out, '/');
    if (slash) *slash = '\0';
    else snprintf(out, len, ".");
    return 0;
}

/* The Python already in the process: 1 and its minor version if one is initialised (a Python host,
 * or another FMU started one), 0 if none, -1 if its libpython is loaded but not initialised. */
static int python_in_process(int *minor) {
    const char *(*get_version)(void) = (const char *(*)(void))dlsym(RTLD_DEFAULT, "Py_GetVersion");
    int (*is_initialized)(void) = (int (*)(void))dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    if (!get_version || !is_initialized) return 0;
    int major = 0;
    if (sscanf(get_version(), "%d.%d", &major, minor) != 2 || major != 3) *minor = -1;
    return is_initialized() ? 1 : -1;
}

/* The interpreter this FMU runs on: the host's if it runs one (any supported version), else the
 * one runtime_choose finds (fmi2_runtime.h), whose libpython is loaded RTLD_GLOBAL so that numpy's
 * extension modules (which do not link libpython) find its symbols in any host. The lock on that
 * libpython serialises the start across every FMU in the process that chose it. */
static int ensure_python(const char *dir, const char *resources, int *minor, char *err, size_t errlen) {
    char supported[256];
    runtime_supported_list(dir, supported, sizeof supported);
    int present = python_in_process(minor);
    if (present == 1) {
        const char *(*get_version)(void) = (const char *(*)(void))dlsym(RTLD_DEFAULT, "Py_GetVersion");
        char release[32];
        snprintf(release, sizeof release, "%s", get_version());
        release[strcspn(release, " ")] = '\0';
        if (*minor < 0 || !runtime_supported(dir, *minor)) {
            snprintf(err, errlen, "the host process runs Python %s: this FMU supports CPython %s", release,
                     supported);
            return -1;
        }
        Dl_info where;
        void *symbol = dlsym(RTLD_DEFAULT, "Py_GetVersion");
        snprintf(runtime_note, sizeof runtime_note, "Python %s of the host process (%s)", release,
                 dladdr(symbol, &where) && where.dli_fname ? where.dli_fname : "linked in");
        runtime_text = NULL;
        return 0;
    }
    int host_minor = *minor;
    if (runtime_choose(dir, resources, &runtime, err, errlen) != 0) return -1;
    *minor = runtime.minor;
    snprintf(runtime_note, sizeof runtime_note, "Python %s at %s (libpython %s): %s", runtime.release,
             runtime.executable, runtime.libpython, runtime.why);
    runtime_text = runtime.text;
    if (present == -1) { /* a libpython is loaded but not started: it must be of the chosen version */
        if (host_minor != runtime.minor) {
            snprintf(err, errlen, "the process has the runtime of Python 3.%d loaded (not started), but %s",
                     host_minor, runtime_note);
            return -1;
        }
        return 0;
    }
    int lock = open(runtime.libpython, O_RDONLY | O_CLOEXEC);
    if (lock >= 0)
        while (flock(lock, LOCK_EX) != 0 && errno == EINTR) {
        }
    int rc = 0;
    if (python_in_process(&host_minor) == 1) { /* another FMU started one meanwhile */
        if (lock >= 0) close(lock);
        return ensure_python(dir, resources, minor, err, errlen);
    }
    if (!dlopen(runtime.libpython, RTLD_NOW | RTLD_GLOBAL | RTLD_NODELETE)) {
        snprintf(err, errlen, "cannot load the Python runtime of %s: %s", runtime.executable, dlerror());
        rc = -1;
    }
    start_lock = lock;
    return rc;
}

/* The interpreter is usable: initialised and not finalising. Before the bridge is loaded: yes. */
static int python_alive(void) {
    if (!py_is_initialized) return 1;
    return py_is_initialized() && !(py_is_finalizing && py_is_finalizing());
}

static int load_bridge(const char *resources, char *err, size_t errlen) {
    if (bridge_ready) return 0;
    char dir[PATH_MAX], path[PATH_MAX + 32];
    if (binary_dir(dir, sizeof dir) != 0) {
        snprintf(err, errlen, "cannot locate the FMU binary itself (dladdr)");
        return -1;
    }
    int minor = -1;
    int rc = ensure_python(dir, resources, &minor, err, errlen);
    if (rc == 0) rc = open_bridge(dir, minor, resources, path, sizeof path, err, errlen);
    if (start_lock >= 0) close(start_lock);
    start_lock = -1;
    if (rc != 0) return -1;
    py_is_initialized = (int (*)(void))dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    py_is_finalizing = (int (*)(void))dlsym(RTLD_DEFAULT, "Py_IsFinalizing"); /* 3.13 */
    if (!py_is_finalizing) py_is_finalizing = (int (*)(void))dlsym(RTLD_DEFAULT, "_Py_IsFinalizing");
    bridge_ready = 1;
    return 0;
}

static int open_bridge(const char *dir, int minor, const char *resources, char *path, size_t pathlen, char *err,
                       size_t errlen) {
    snprintf(path, pathlen, "%s/fmi2_python3%d.so", dir, minor);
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
    return bridge.init(resources, runtime_text, err, errlen);
}

/* Exported for `harness doctor`: the interpreter THE ORDER (fmi2_runtime.h) chooses for a host
 * without Python, as `key=value` lines (`why=`, `error=`, the probe's answer), never starting it. */
EXPORT int fmi2py_runtime_choice(const char *resources, char *out, size_t len) {
    char dir[PATH_MAX], err[4096];
    static fmi2_runtime choice;
    if (binary_dir(dir, sizeof dir) != 0) {
        snprintf(out, len, "error=cannot locate the FMU binary itself (dladdr)\n");
        return -1;
    }
    pthread_mutex_lock(&load_lock);
    int rc = runtime_choose(dir, resources, &choice, err, sizeof err);
    char supported[256];
    runtime_supported_list(dir, supported, sizeof supported);
    if (rc == 0) snprintf(out, len, "supported=%s\nwhy=%s\n%s", supported, choice.why, choice.text);
    else snprintf(out, len, "supported=%s\nerror=%s\n", supported, err);
    pthread_mutex_unlock(&load_lock);
    return rc;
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
    int rc = load_bridge(resources, err, sizeof err);
    pthread_mutex_unlock(&load_lock);
    if (rc != 0) {
        host_log(functions, instanceName, "fmi2Instantiate: %s", err);
        return NULL;
    }
    if (!python_alive()) return NULL; /* the host's Python has finalised (its logger may be Python) */
    if (loggingOn && functions && functions->logger)
        functions->logger(functions->componentEnvironment, instanceName, fmi2OK, "logPythonRuntime", "%s",
                          runtime_note);
    return bridge.Instantiate(instanceName, fmuType, fmuGUID, resources, functions, visible, loggingOn);
}

/* Calls made before a successful fmi2Instantiate have no instance: fmi2Error. Calls after the
 * interpreter is gone (a host's cleanup at its exit, after its Python finalised): fmi2Error without
 * touching Python, and without a message: the host's logger may be Python code of that interpreter.
 * The instance's memory goes with the process. */
#define READY_OR(value) if (!bridge_ready || !c || !python_alive()) return value

EXPORT void fmi2FreeInstance(fmi2Component c) {
    if (bridge_ready && c && python_alive()) bridge.FreeInstance(c);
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
