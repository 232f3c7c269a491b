/* fmi2_python.c - the Python side of our FMI 2.0 co-simulation export library.
 *
 * Loaded by fmi2_loader.c (the FMU binary `<modelIdentifier>.so`) once the Python runtime is in the
 * process's global symbol scope. It starts an interpreter if the host has none (isolated, from the
 * executable and module search path of the interpreter fmi2_runtime.c chose, no signal handlers,
 * never finalised), then drives the slave class of the FMU (a pythonfmu-style `Fmi2Slave` subclass, found
 * by resources/fmi2_boot.py) with the same method protocol pythonfmu uses.
 *
 * Status codes, as FMI 2.0 defines them:
 *   - a Python exception raised by the slave -> fmi2Error from that call, with the message logged;
 *   - do_step returning False                -> fmi2Discard (step refused, instance still usable);
 *   - a warning logged during a call          -> fmi2Warning (the call itself succeeded);
 *   - fmi2Fatal only when the interpreter itself cannot be used.
 * Messages at warning level and above always reach the host's logger; lower ones only while debug
 * logging is on (and, when categories were given, only those categories).
 *
 * Nothing here registers an exit handler or a library destructor: the interpreter is left to the
 * process's exit, so no code of ours runs after `main` returns (the pythonfmu 0.7 crash at exit).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define EXPORT __attribute__((visibility("default")))

/* The value references of the host's last call of one kind (hosts pass the same array every step),
 * as a Python tuple, and the slave's prepared accessor for them (`real_reader`/`real_writer` of
 * fmus/common/slave.py), or NULL: then the slave's `get_real`/`set_real` is called with the tuple.
 * An accessor is either a callable (returns the values / takes them as a list) or a pair
 * `(hook, array)`: the slave's float64 array of Reals indexed by value reference, read or written
 * here in place through its buffer (`data`, `len` doubles; every prepared reference checked below
 * `len`), the hook called before reading or after writing. */
typedef struct {
    fmi2ValueReference *vr;
    size_t n;
    PyObject *vrs;
    PyObject *plan;
    Py_buffer view; /* of the array of a `(hook, array)` accessor (view.obj NULL otherwise) */
    double *data;
    Py_ssize_t len;
    unsigned states; /* the machine states in which every prepared reference may be read / written */
} Prepared;

/* The co-simulation state machine of FMI 2.0 (section 4.2.4), one bit per state. */
enum {
    ST_INSTANTIATED = 1 << 0,
    ST_INIT = 1 << 1,          /* initialization mode */
    ST_STEP_COMPLETE = 1 << 2,
    ST_STEP_FAILED = 1 << 3,   /* fmi2DoStep returned fmi2Discard */
    ST_TERMINATED = 1 << 4,
    ST_ERROR = 1 << 5,         /* a call that does work failed (fmi2Error) */
};
#define ST_ANY (ST_INSTANTIATED | ST_INIT | ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED | ST_ERROR)

/* What the bridge knows of one variable (from the slave's registered variables): its type and the
 * machine states in which it may be read and written (FMI 2.0's rules for fmi2Get and fmi2Set). */
typedef struct {
    char *name;       /* NULL: no variable has this value reference */
    char type;        /* 'R', 'I', 'B', 'S' */
    char *causality, *variability;
    unsigned get_states, set_states;
} VarInfo;

typedef struct {
    char *name;
    char *guid;          /* as the host passed it (checked against the build's at fmi2Instantiate) */
    fmi2CallbackFunctions callbacks;
    int logging_on;
    char **categories;
    size_t n_categories;
    PyObject *cls;       /* the slave class */
    PyObject *slave;     /* the slave instance */
    PyObject *strings;   /* keeps the buffers of the last fmi2GetString alive */
    PyObject *init_kwargs;
    int state;               /* one ST_* bit */
    double time;             /* the FMU's own time: the start time, then t + h after every step */
    double time_tolerance;   /* of the project's time rule (fmus/common/time_rule.py) */
    VarInfo *vars;           /* indexed by value reference */
    size_t n_vars;
    PyObject **fmu_states;   /* the FMU states handed out by this instance and not freed yet */
    size_t n_fmu_states, cap_fmu_states;
    Prepared get_real, set_real;
} Instance;

static PyObject *boot_namespace; /* globals of resources/fmi2_boot.py, one per FMU binary */
/* interned names of the attributes looked up on every call (created with the boot namespace) */
static PyObject *str_log_queue, *str_get_real, *str_set_real, *str_real_reader, *str_real_writer, *str_do_step;

/* ---------------------------------------------------------------------------------- logging */
static int category_enabled(const Instance *c, const char *category) {
    if (c->n_categories == 0) return 1;
    for (size_t i = 0; i < c->n_categories; ++i)
        if (category && strcmp(c->categories[i], category) == 0) return 1;
    return 0;
}

static void log_message(const Instance *c, fmi2Status status, const char *category, const char *text) {
    if (!c->callbacks.logger) return;
    if (status < fmi2Warning && !(c->logging_on && category_enabled(c, category))) return;
    /* the logger's message is a printf format: never pass text with '%' as the format itself */
    if (strchr(text, '%'))
        c->callbacks.logger(c->callbacks.componentEnvironment, c->name, status, category, "%s", text);
    else
        c->callbacks.logger(c->callbacks.componentEnvironment, c->name, status, category, text);
}

static const char *status_category(fmi2Status status) {
    switch (status) {
    case fmi2OK: return "logAll";
    case fmi2Warning: return "logStatusWarning";
    case fmi2Discard: return "logStatusDiscard";
    case fmi2Error: return "logStatusError";
    default: return "logStatusFatal";
    }
}

static void log_formatted(const Instance *c, fmi2Status status, const char *fmt, ...) {
    char text[2048];
    va_list args;
    va_start(args, fmt);
    vsnprintf(text, sizeof text, fmt, args);
    va_end(args);
    log_message(c, status, status_category(status), text);
}

/* Pass the slave's queued log messages to the host; returns the worst status among them. */
static fmi2Status flush_log(const Instance *c) {
    fmi2Status worst = fmi2OK;
    if (!c->slave) return worst;
    PyObject *queue = PyObject_GetAttr(c->slave, str_log_queue);
    if (!queue) { PyErr_Clear(); return worst; }
    if (PyList_CheckExact(queue) && PyList_GET_SIZE(queue) == 0) { Py_DECREF(queue); return worst; }
    /* take the messages out first: formatting one runs Python code, which may touch the queue */
    PyObject *messages = PyList_Check(queue) ? PyList_GetSlice(queue, 0, PyList_GET_SIZE(queue)) : NULL;
    if (messages) PyList_SetSlice(queue, 0, PyList_GET_SIZE(messages), NULL);
    if (PyErr_Occurred()) PyErr_Clear();
    if (messages) {
        Py_ssize_t n = PyList_GET_SIZE(messages);
        for (Py_ssize_t i = 0; i < n; ++i) {
            PyObject *msg = PyList_GET_ITEM(messages, i);
            PyObject *status = PyObject_GetAttrString(msg, "status");
            PyObject *category = PyObject_GetAttrString(msg, "category");
            PyObject *text = PyObject_GetAttrString(msg, "msg");
            long s = status ? PyLong_AsLong(status) : fmi2Error;
            const char *cat = (category && PyUnicode_Check(category)) ? PyUnicode_AsUTF8(category) : NULL;
            PyObject *text_str = text ? PyObject_Str(text) : NULL;
            const char *t = text_str ? PyUnicode_AsUTF8(text_str) : NULL;
            if (PyErr_Occurred()) PyErr_Clear();
            if (s < fmi2OK || s > fmi2Fatal) s = fmi2Error;
            log_message(c, (fmi2Status)s, cat ? cat : status_category((fmi2Status)s), t ? t : "(unreadable)");
            if (s > worst) worst = (fmi2Status)s;
            Py_XDECREF(status);
            Py_XDECREF(category);
            Py_XDECREF(text);
            Py_XDECREF(text_str);
        }
        Py_DECREF(messages);
    }
    Py_DECREF(queue);
    return worst;
}

/* Log the pending Python exception (type, message, where) and clear it. */
static void log_exception(const Instance *c, const char *function) {
    PyObject *type, *value, *traceback;
    PyErr_Fetch(&type, &value, &traceback);
    PyErr_NormalizeException(&type, &value, &traceback);
    if (traceback && value) PyException_SetTraceback(value, traceback);
    const char *text = NULL;
    PyObject *described = NULL;
    PyObject *describe = boot_namespace ? PyDict_GetItemString(boot_namespace, "describe_exception") : NULL;
    if (describe && value) described = PyObject_CallFunctionObjArgs(describe, value, NULL);
    if (!described && value) { PyErr_Clear(); described = PyObject_Str(value); }
    if (described) text = PyUnicode_AsUTF8(described);
    if (PyErr_Occurred()) PyErr_Clear();
    log_formatted(c, fmi2Error, "%s: %s", function, text ? text : "unknown Python error");
    Py_XDECREF(described);
    Py_XDECREF(type);
    Py_XDECREF(value);
    Py_XDECREF(traceback);
}

/* The status of a finished call: fmi2Error if it raised (logged), else `status` raised to
 * fmi2Warning when the slave logged a warning (or worse) during the call. */
static fmi2Status finish(const Instance *c, PyObject *result, fmi2Status status, const char *function) {
    if (!result) { /* the slave's own messages first, then the exception (kept aside meanwhile) */
        PyObject *type, *value, *traceback;
        PyErr_Fetch(&type, &value, &traceback);
        flush_log(c);
        PyErr_Restore(type, value, traceback);
        log_exception(c, function);
        return fmi2Error;
    }
    fmi2Status logged = flush_log(c);
    return (status == fmi2OK && logged >= fmi2Warning) ? fmi2Warning : status;
}

/* ---------------------------------------------------------------------------------- interpreter */
/* The embedded interpreter's configuration from the chosen interpreter's answer to
 * resources/fmi2_probe.py (`executable=`, `path=` lines; fmi2_runtime.c ran it). */
static int read_runtime(const char *runtime, PyConfig *config, char *err, size_t errlen) {
    int ok = 0;
    for (const char *line = runtime; line && *line;) {
        const char *end = strchr(line, '\n');
        size_t n = end ? (size_t)(end - line) : strlen(line);
        char entry[8192];
        if (n >= sizeof entry) {
            snprintf(err, errlen, "the chosen Python's answer has a line of %zu bytes", n);
            return -1;
        }
        memcpy(entry, line, n);
        entry[n] = '\0';
        line = end ? end + 1 : NULL;
        char *eq = strchr(entry, '=');
        if (!eq) continue;
        *eq = '\0';
        const char *key = entry, *value = eq + 1;
        PyStatus status = PyStatus_Ok();
        if (strcmp(key, "executable") == 0) {
            status = PyConfig_SetBytesString(config, &config->program_name, value);
            if (!PyStatus_Exception(status))
                status = PyConfig_SetBytesString(config, &config->executable, value);
        } else if (strcmp(key, "path") == 0) {
            wchar_t *wide = Py_DecodeLocale(value, NULL);
            if (!wide) {
                snprintf(err, errlen, "undecodable path %s", value);
                return -1;
            }
            status = PyWideStringList_Append(&config->module_search_paths, wide);
            PyMem_RawFree(wide);
            config->module_search_paths_set = 1;
            ok = 1;
        }
        if (PyStatus_Exception(status)) {
            snprintf(err, errlen, "%s: %s", key, status.err_msg ? status.err_msg : "error");
            return -1;
        }
    }
    if (!ok) {
        snprintf(err, errlen, "the chosen Python names no module search path");
        return -1;
    }
    return 0;
}

/* 1 if one of the chosen paths holds the standard library (os.py and encodings/): a failed
 * Py_InitializeFromConfig would leave the runtime unusable for every later FMU in the process. */
static int has_stdlib(const PyConfig *config) {
    for (Py_ssize_t i = 0; i < config->module_search_paths.length; ++i) {
        char os_py[PATH_MAX], encodings[PATH_MAX];
        snprintf(os_py, sizeof os_py, "%ls/os.py", config->module_search_paths.items[i]);
        snprintf(encodings, sizeof encodings, "%ls/encodings/__init__.py", config->module_search_paths.items[i]);
        FILE *a = fopen(os_py, "r"), *b = fopen(encodings, "r");
        int found = a && b;
        if (a) fclose(a);
        if (b) fclose(b);
        if (found) return 1;
    }
    return 0;
}

/* Start an interpreter unless the process runs one, from `runtime` (the chosen interpreter's
 * answer to fmi2_probe.py; NULL when the process runs Python already); then load
 * resources/fmi2_boot.py (once per FMU binary). Returns 0, or -1 with a message in `err`. Called
 * with the GIL NOT held. */
EXPORT int fmi2py_init(const char *resources, const char *runtime, char *err, size_t errlen) {
    if (!Py_IsInitialized()) {
        if (!runtime) {
            snprintf(err, errlen, "no Python runtime was chosen for this process");
            return -1;
        }
        PyConfig config;
        PyConfig_InitIsolatedConfig(&config); /* ignores PYTHON* variables and the user site */
        config.install_signal_handlers = 0;   /* the host owns SIGINT */
        config.site_import = 0;               /* the chosen paths are the whole search path */
        config.write_bytecode = 0;            /* never write into the FMU's folder */
        config.use_frozen_modules = 0;        /* stdlib from source: os.__file__ etc. as in python3 */
        if (read_runtime(runtime, &config, err, errlen) != 0) {
            PyConfig_Clear(&config);
            return -1;
        }
        if (!has_stdlib(&config)) {
            snprintf(err, errlen, "the embedded Python did not start: no standard library (os.py and "
                     "encodings/) in the module search path of the chosen Python");
            PyConfig_Clear(&config);
            return -1;
        }
        PyStatus status = Py_InitializeFromConfig(&config);
        PyConfig_Clear(&config);
        if (PyStatus_Exception(status)) {
            snprintf(err, errlen, "the embedded Python did not start: %s%s%s",
                     status.func ? status.func : "", status.func ? ": " : "",
                     status.err_msg ? status.err_msg : "error");
            return -1;
        }
        PyEval_SaveThread(); /* release the GIL: every call below takes it with PyGILState_Ensure */
    }
    if (boot_namespace) return 0;

    PyGILState_STATE gil = PyGILState_Ensure();
    int rc = -1;
    if (!str_log_queue) str_log_queue = PyUnicode_InternFromString("log_queue");
    if (!str_get_real) str_get_real = PyUnicode_InternFromString("get_real");
    if (!str_set_real) str_set_real = PyUnicode_InternFromString("set_real");
    if (!str_real_reader) str_real_reader = PyUnicode_InternFromString("real_reader");
    if (!str_real_writer) str_real_writer = PyUnicode_InternFromString("real_writer");
    if (!str_do_step) str_do_step = PyUnicode_InternFromString("do_step");
    char boot_path[PATH_MAX];
    snprintf(boot_path, sizeof boot_path, "%s/fmi2_boot.py", resources);
    FILE *f = fopen(boot_path, "rb");
    char *source = NULL;
    if (!str_log_queue || !str_get_real || !str_set_real || !str_real_reader || !str_real_writer || !str_do_step) {
        PyErr_Clear();
        snprintf(err, errlen, "out of memory");
        if (f) fclose(f);
        goto done;
    }
    if (!f) {
        snprintf(err, errlen, "cannot read %s", boot_path);
        goto done;
    }
    fseek(f, 0, SEEK_END);
    long size = ftell(f);
    fseek(f, 0, SEEK_SET);
    source = size >= 0 ? malloc((size_t)size + 1) : NULL;
    if (!source || fread(source, 1, (size_t)size, f) != (size_t)size) {
        snprintf(err, errlen, "cannot read %s", boot_path);
        fclose(f);
        goto done;
    }
    fclose(f);
    source[size] = '\0';
    PyObject *code = Py_CompileString(source, boot_path, Py_file_input);
    PyObject *globals = PyDict_New();
    if (code && globals) {
        PyDict_SetItemString(globals, "__builtins__", PyEval_GetBuiltins());
        PyObject *name = PyUnicode_FromString("fmi2_boot");
        PyDict_SetItemString(globals, "__name__", name);
        Py_XDECREF(name);
        PyObject *result = PyEval_EvalCode(code, globals, globals);
        if (result) {
            Py_DECREF(result);
            boot_namespace = globals;
            globals = NULL;
            rc = 0;
        }
    }
    if (rc != 0) {
        PyObject *type, *value, *traceback;
        PyErr_Fetch(&type, &value, &traceback);
        PyObject *text = value ? PyObject_Str(value) : NULL;
        snprintf(err, errlen, "%s failed: %s", boot_path, text ? PyUnicode_AsUTF8(text) : "unknown error");
        Py_XDECREF(text);
        Py_XDECREF(type);
        Py_XDECREF(value);
        Py_XDECREF(traceback);
        PyErr_Clear();
    }
    Py_XDECREF(code);
    Py_XDECREF(globals);
done:
    free(source);
    PyGILState_Release(gil);
    return rc;
}

/* ---------------------------------------------------------------------------------- state machine */
static const char *state_name(int state) {
    switch (state) {
    case ST_INSTANTIATED: return "instantiated";
    case ST_INIT: return "initializationMode";
    case ST_STEP_COMPLETE: return "stepComplete";
    case ST_STEP_FAILED: return "stepFailed";
    case ST_TERMINATED: return "terminated";
    case ST_ERROR: return "error";
    default: return "unknown";
    }
}

/* "stepComplete or stepFailed": the states of a mask, for the log. */
static void states_text(unsigned mask, char *out, size_t len) {
    out[0] = '\0';
    size_t used = 0;
    for (int bit = ST_INSTANTIATED; bit <= ST_ERROR; bit <<= 1) {
        if (!(mask & (unsigned)bit)) continue;
        int n = snprintf(out + used, len - used, "%s%s", used ? ", " : "", state_name(bit));
        if (n < 0 || (size_t)n >= len - used) break;
        used += (size_t)n;
    }
    if (!used) snprintf(out, len, "no state");
}

/* 1 if `function` may be called in the instance's state; else logs why (fmi2Error) and returns 0. */
static int allowed(const Instance *c, const char *function, unsigned mask) {
    if (mask & (unsigned)c->state) return 1;
    char text[256];
    states_text(mask, text, sizeof text);
    log_formatted(c, fmi2Error, "%s: not allowed in state %s (only in: %s)", function, state_name(c->state), text);
    return 0;
}

/* Log a refused argument (fmi2Error); returns fmi2Error. */
static fmi2Status refuse(const Instance *c, const char *fmt, ...) {
    char text[2048];
    va_list args;
    va_start(args, fmt);
    vsnprintf(text, sizeof text, fmt, args);
    va_end(args);
    log_message(c, fmi2Error, "logStatusError", text);
    return fmi2Error;
}

/* The status of a call that does work, and the instance's next state: `next` when it succeeded
 * (fmi2OK, fmi2Warning), ST_ERROR when it failed with fmi2Error. */
static fmi2Status advance(Instance *c, fmi2Status status, int next) {
    if (status <= fmi2Warning) c->state = next;
    else if (status == fmi2Error) c->state = ST_ERROR;
    return status;
}

/* ---------------------------------------------------------------------------------- variables */
static const char *type_name(char type) {
    switch (type) {
    case 'R': return "Real";
    case 'I': return "Integer";
    case 'B': return "Boolean";
    case 'S': return "String";
    default: return "unknown";
    }
}

/* FMI 2.0 (co-simulation, section 4.2.4) on fmi2Set: before initialisation, variables with a start
 * value (initial exact or approx) and inputs; in initialization mode, initial exact and inputs;
 * between steps, inputs and tunable parameters only. fmi2Get: everything from initialization mode
 * on; before it, only what has a start value (nothing is computed yet). Never constants. */
static void variability_rules(VarInfo *v, const char *initial) {
    int input = strcmp(v->causality, "input") == 0;
    int parameter = strcmp(v->causality, "parameter") == 0;
    int constant = strcmp(v->variability, "constant") == 0;
    int exact = strcmp(initial, "exact") == 0, approx = strcmp(initial, "approx") == 0;
    v->set_states = 0;
    if (!constant) {
        if (exact || approx || input) v->set_states |= ST_INSTANTIATED;
        if (exact || input) v->set_states |= ST_INIT;
        if (input || (parameter && strcmp(v->variability, "tunable") == 0)) v->set_states |= ST_STEP_COMPLETE;
    }
    v->get_states = ST_INIT | ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED | ST_ERROR;
    if (exact || approx || input || constant) v->get_states |= ST_INSTANTIATED;
}

static void free_vars(Instance *c) {
    for (size_t i = 0; i < c->n_vars; ++i) {
        free(c->vars[i].name);
        free(c->vars[i].causality);
        free(c->vars[i].variability);
    }
    free(c->vars);
    c->vars = NULL;
    c->n_vars = 0;
}

/* Read the slave's variables and time tolerance (fmi2_boot.describe_slave). With the GIL. */
static int describe_slave(Instance *c) {
    PyObject *describe = PyDict_GetItemString(boot_namespace, "describe_slave");
    PyObject *info = describe ? PyObject_CallOneArg(describe, c->slave) : NULL;
    PyObject *rows = NULL;
    double tolerance = 0.0;
    if (!info) return -1;
    if (!PyArg_ParseTuple(info, "dO!", &tolerance, &PyList_Type, &rows)) { Py_DECREF(info); return -1; }
    size_t n = 0;
    for (Py_ssize_t i = 0; i < PyList_GET_SIZE(rows); ++i) {
        unsigned long vr = PyLong_AsUnsignedLong(PyTuple_GetItem(PyList_GET_ITEM(rows, i), 0));
        if (PyErr_Occurred()) { Py_DECREF(info); return -1; }
        if (vr + 1 > n) n = vr + 1;
    }
    c->vars = calloc(n ? n : 1, sizeof *c->vars);
    if (!c->vars) { Py_DECREF(info); PyErr_NoMemory(); return -1; }
    c->n_vars = n;
    for (Py_ssize_t i = 0; i < PyList_GET_SIZE(rows); ++i) {
        unsigned int vr;
        const char *name, *type, *causality, *variability, *initial;
        if (!PyArg_ParseTuple(PyList_GET_ITEM(rows, i), "Isssss", &vr, &name, &type, &causality, &variability,
                              &initial)) {
            Py_DECREF(info);
            return -1;
        }
        VarInfo *v = &c->vars[vr];
        free(v->name); free(v->causality); free(v->variability);
        v->name = strdup(name);
        v->causality = strdup(causality);
        v->variability = strdup(variability);
        v->type = strcmp(type, "Real") == 0 ? 'R' : strcmp(type, "Integer") == 0 ? 'I'
                : strcmp(type, "Boolean") == 0 ? 'B' : strcmp(type, "String") == 0 ? 'S' : '?';
        if (!v->name || !v->causality || !v->variability) { Py_DECREF(info); PyErr_NoMemory(); return -1; }
        variability_rules(v, initial);
    }
    c->time_tolerance = tolerance;
    Py_DECREF(info);
    return 0;
}

/* The states in which all of vr[0..nvr) may be read (set = 0) or written (set = 1) as `type`; 0 if
 * one of them is no variable of that type. */
static unsigned vrs_states(const Instance *c, const fmi2ValueReference vr[], size_t nvr, char type, int set) {
    unsigned states = ST_ANY;
    for (size_t i = 0; i < nvr; ++i) {
        if (vr[i] >= c->n_vars || c->vars[vr[i]].type != type) return 0;
        states &= set ? c->vars[vr[i]].set_states : c->vars[vr[i]].get_states;
    }
    return states;
}

/* Check the arguments of a get or set: the array pointers, nvr, every value reference (a variable of
 * `type`, readable / writable in the current state). 1 if fine, else 0 with the first culprit logged. */
static int check_values(const Instance *c, const char *function, const fmi2ValueReference vr[], size_t nvr,
                        const void *value, char type, int set) {
    if (!vr || !value) {
        refuse(c, "%s: %s is NULL (nvr = %zu)", function, !vr ? "the value reference array" : "the value array", nvr);
        return 0;
    }
    if (nvr > c->n_vars) {
        refuse(c, "%s: nvr = %zu, but this FMU has %zu variables", function, nvr, c->n_vars);
        return 0;
    }
    for (size_t i = 0; i < nvr; ++i) {
        const VarInfo *v = vr[i] < c->n_vars ? &c->vars[vr[i]] : NULL;
        if (!v || !v->name) {
            refuse(c, "%s: value reference %u (vr[%zu]) is no variable of this FMU", function, vr[i], i);
            return 0;
        }
        if (v->type != type) {
            refuse(c, "%s: value reference %u (vr[%zu]) is %s, a %s variable", function, vr[i], i, v->name,
                   type_name(v->type));
            return 0;
        }
        unsigned states = set ? v->set_states : v->get_states;
        if (!(states & (unsigned)c->state)) {
            char text[256];
            states_text(states, text, sizeof text);
            refuse(c, "%s: %s (causality %s, variability %s) cannot be %s in state %s (only in: %s)", function,
                   v->name, v->causality, v->variability, set ? "set" : "read", state_name(c->state), text);
            return 0;
        }
    }
    return 1;
}

#define GET_STATES (ST_ANY)
#define SET_STATES (ST_INSTANTIATED | ST_INIT | ST_STEP_COMPLETE)

/* ---------------------------------------------------------------------------------- life cycle */
static void clear_prepared(Prepared *p) { /* with the GIL */
    free(p->vr);
    Py_CLEAR(p->vrs);
    Py_CLEAR(p->plan);
    if (p->view.obj) PyBuffer_Release(&p->view);
    p->view.obj = NULL;
    p->data = NULL;
    p->len = 0;
    p->vr = NULL;
    p->n = 0;
    p->states = 0;
}

static void free_fmu_states(Instance *c) { /* with the GIL */
    for (size_t i = 0; i < c->n_fmu_states; ++i) Py_XDECREF(c->fmu_states[i]);
    free(c->fmu_states);
    c->fmu_states = NULL;
    c->n_fmu_states = c->cap_fmu_states = 0;
}

static void free_instance(Instance *c) {
    if (!c) return;
    for (size_t i = 0; i < c->n_categories; ++i) free(c->categories[i]);
    free(c->categories);
    free_vars(c);
    free(c->name);
    free(c->guid);
    free(c);
}

EXPORT fmi2Component fmi2py_Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                        fmi2String resources, const fmi2CallbackFunctions *functions,
                                        fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance *c = calloc(1, sizeof *c);
    if (!c) return NULL;
    c->name = strdup(instanceName ? instanceName : "");
    c->guid = strdup(fmuGUID ? fmuGUID : "");
    if (functions) c->callbacks = *functions;
    c->logging_on = loggingOn ? 1 : 0;
    c->state = ST_INSTANTIATED;
    if (!c->name || !c->guid) {
        free_instance(c);
        return NULL;
    }
    if (!instanceName || !fmuGUID || !resources) {
        const char *what = !instanceName ? "instanceName" : !fmuGUID ? "fmuGUID" : "fmuResourceLocation";
        if (c->callbacks.logger) log_formatted(c, fmi2Error, "fmi2Instantiate: %s is NULL", what);
        else fprintf(stderr, "[fmi2Error] %s: fmi2Instantiate: %s is NULL\n", c->name, what); /* as the loader */
        free_instance(c);
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        log_formatted(c, fmi2Error, "fmi2Instantiate: this FMU supports co-simulation only");
        free_instance(c);
        return NULL;
    }
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *load = PyDict_GetItemString(boot_namespace, "load_slave_class");
    c->cls = load ? PyObject_CallFunction(load, "ss", resources, fmuGUID) : NULL;
    if (c->cls) {
        c->init_kwargs = Py_BuildValue("{s:s,s:s,s:O}", "instance_name", c->name, "resources", resources,
                                       "visible", visible ? Py_True : Py_False);
        PyObject *args = PyTuple_New(0);
        c->slave = c->init_kwargs ? PyObject_Call(c->cls, args, c->init_kwargs) : NULL;
        Py_XDECREF(args);
    }
    if (!c->slave || describe_slave(c) != 0) {
        log_exception(c, "fmi2Instantiate");
        Py_XDECREF(c->slave);
        Py_XDECREF(c->cls);
        Py_XDECREF(c->init_kwargs);
        PyGILState_Release(gil);
        free_instance(c);
        return NULL;
    }
    flush_log(c);
    PyGILState_Release(gil);
    return c;
}

EXPORT void fmi2py_FreeInstance(fmi2Component component) {
    Instance *c = component;
    if (!c) return;
    PyGILState_STATE gil = PyGILState_Ensure();
    flush_log(c);
    clear_prepared(&c->get_real);
    clear_prepared(&c->set_real);
    free_fmu_states(c);
    Py_XDECREF(c->slave);
    Py_XDECREF(c->cls);
    Py_XDECREF(c->strings);
    Py_XDECREF(c->init_kwargs);
    PyGILState_Release(gil);
    free_instance(c);
}

EXPORT fmi2Status fmi2py_SetDebugLogging(fmi2Component component, fmi2Boolean loggingOn, size_t nCategories,
                                         const fmi2String categories[]) {
    Instance *c = component;
    if (!c) return fmi2Error;
    if (nCategories > 0 && !categories)
        return refuse(c, "fmi2SetDebugLogging: categories is NULL (nCategories = %zu)", nCategories);
    char **copy = nCategories ? calloc(nCategories, sizeof *copy) : NULL;
    if (nCategories && !copy) return refuse(c, "fmi2SetDebugLogging: out of memory for %zu categories", nCategories);
    for (size_t i = 0; i < nCategories; ++i) {
        copy[i] = strdup(categories[i] ? categories[i] : "");
        if (!copy[i]) {
            for (size_t j = 0; j < i; ++j) free(copy[j]);
            free(copy);
            return refuse(c, "fmi2SetDebugLogging: out of memory");
        }
    }
    for (size_t i = 0; i < c->n_categories; ++i) free(c->categories[i]);
    free(c->categories);
    c->categories = copy;
    c->n_categories = nCategories;
    c->logging_on = loggingOn ? 1 : 0;
    return fmi2OK;
}

/* A method call without arguments whose result is ignored. */
static fmi2Status call_method(Instance *c, const char *function, const char *method) {
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *result = PyObject_CallMethod(c->slave, method, NULL);
    fmi2Status status = finish(c, result, fmi2OK, function);
    Py_XDECREF(result);
    PyGILState_Release(gil);
    return status;
}

EXPORT fmi2Status fmi2py_SetupExperiment(fmi2Component component, fmi2Boolean toleranceDefined,
                                         fmi2Real tolerance, fmi2Real startTime, fmi2Boolean stopTimeDefined,
                                         fmi2Real stopTime) {
    Instance *c = component;
    if (!c) return fmi2Error;
    if (!allowed(c, "fmi2SetupExperiment", ST_INSTANTIATED)) return fmi2Error;
    if (!isfinite(startTime)) return refuse(c, "fmi2SetupExperiment: startTime %g is not finite", startTime);
    if (toleranceDefined && !(isfinite(tolerance) && tolerance > 0.0))
        return refuse(c, "fmi2SetupExperiment: tolerance %g is not a finite positive number", tolerance);
    if (stopTimeDefined && !(isfinite(stopTime) && stopTime > startTime))
        return refuse(c, "fmi2SetupExperiment: stopTime %.17g is not a finite time after startTime %.17g",
                      stopTime, startTime);
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *result = PyObject_CallMethod(c->slave, "setup_experiment", "(dNN)", startTime,
                                           stopTimeDefined ? PyFloat_FromDouble(stopTime) : Py_NewRef(Py_None),
                                           toleranceDefined ? PyFloat_FromDouble(tolerance) : Py_NewRef(Py_None));
    fmi2Status status = finish(c, result, fmi2OK, "fmi2SetupExperiment");
    if (status <= fmi2Warning) c->time = startTime;
    Py_XDECREF(result);
    PyGILState_Release(gil);
    return status;
}

EXPORT fmi2Status fmi2py_EnterInitializationMode(fmi2Component component) {
    Instance *c = component;
    if (!c) return fmi2Error;
    if (!allowed(c, "fmi2EnterInitializationMode", ST_INSTANTIATED)) return fmi2Error;
    return advance(c, call_method(c, "fmi2EnterInitializationMode", "enter_initialization_mode"), ST_INIT);
}

EXPORT fmi2Status fmi2py_ExitInitializationMode(fmi2Component component) {
    Instance *c = component;
    if (!c) return fmi2Error;
    if (!allowed(c, "fmi2ExitInitializationMode", ST_INIT)) return fmi2Error;
    return advance(c, call_method(c, "fmi2ExitInitializationMode", "exit_initialization_mode"), ST_STEP_COMPLETE);
}

EXPORT fmi2Status fmi2py_Terminate(fmi2Component component) {
    Instance *c = component;
    if (!c) return fmi2Error;
    if (!allowed(c, "fmi2Terminate", ST_STEP_COMPLETE | ST_STEP_FAILED)) return fmi2Error;
    return advance(c, call_method(c, "fmi2Terminate", "terminate"), ST_TERMINATED);
}

EXPORT fmi2Status fmi2py_Reset(fmi2Component component) {
    Instance *c = component;
    if (!c) return fmi2Error;
    PyGILState_STATE gil = PyGILState_Ensure();
    flush_log(c);
    PyObject *args = PyTuple_New(0);
    PyObject *fresh = args ? PyObject_Call(c->cls, args, c->init_kwargs) : NULL;
    Py_XDECREF(args);
    fmi2Status status = fmi2OK;
    if (fresh) {
        clear_prepared(&c->get_real); /* the prepared accessors belong to the old slave */
        clear_prepared(&c->set_real);
        Py_XSETREF(c->slave, fresh);
        c->time = 0.0;
        c->state = ST_INSTANTIATED;
        status = finish(c, fresh, fmi2OK, "fmi2Reset");
    } else {
        log_exception(c, "fmi2Reset");
        status = fmi2Error;
        c->state = ST_ERROR;
    }
    PyGILState_Release(gil);
    return status;
}

EXPORT fmi2Status fmi2py_DoStep(fmi2Component component, fmi2Real currentCommunicationPoint,
                                fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    Instance *c = component;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!c) return fmi2Error;
    if (!allowed(c, "fmi2DoStep", ST_STEP_COMPLETE)) return fmi2Error;
    if (!(isfinite(communicationStepSize) && communicationStepSize > 0.0))
        return refuse(c, "fmi2DoStep: communicationStepSize %g is not a finite positive number",
                      communicationStepSize);
    /* the project's time rule: within 1e-9 max(1, |t|) of the FMU's own time */
    if (!(fabs(currentCommunicationPoint - c->time) <= c->time_tolerance * fmax(1.0, fabs(c->time))))
        return refuse(c, "fmi2DoStep: currentCommunicationPoint %.17g is not this FMU's time %.17g",
                      currentCommunicationPoint, c->time);
    PyGILState_STATE gil = PyGILState_Ensure();
    /* the hot call of every step: the interned method name, the two floats, no argument tuple */
    PyObject *args[3] = {c->slave, PyFloat_FromDouble(currentCommunicationPoint),
                         PyFloat_FromDouble(communicationStepSize)};
    PyObject *result = (args[1] && args[2])
                           ? PyObject_VectorcallMethod(str_do_step, args, 3 | PY_VECTORCALL_ARGUMENTS_OFFSET, NULL)
                           : NULL;
    Py_XDECREF(args[1]);
    Py_XDECREF(args[2]);
    fmi2Status status = fmi2OK;
    if (result) {
        int accepted = PyObject_IsTrue(result);
        if (accepted < 0) {
            Py_CLEAR(result);
        } else if (!accepted) {
            status = fmi2Discard;
        }
    }
    status = finish(c, result, status, "fmi2DoStep");
    if (status <= fmi2Warning) c->time = currentCommunicationPoint + communicationStepSize;
    if (status == fmi2Discard) c->state = ST_STEP_FAILED;
    else advance(c, status, ST_STEP_COMPLETE);
    Py_XDECREF(result);
    PyGILState_Release(gil);
    return status;
}

/* ---------------------------------------------------------------------------------- values */
static PyObject *vr_list(const fmi2ValueReference vr[], size_t nvr) {
    PyObject *list = PyList_New((Py_ssize_t)nvr);
    if (!list) return NULL;
    for (size_t i = 0; i < nvr; ++i) {
        PyObject *item = PyLong_FromUnsignedLong(vr[i]);
        if (!item) { Py_DECREF(list); return NULL; }
        PyList_SET_ITEM(list, (Py_ssize_t)i, item);
    }
    return list;
}

/* Call `method(vrs)` and check that it returned a sequence of nvr items (a new list, or NULL). */
static PyObject *get_values(Instance *c, const char *method, const fmi2ValueReference vr[], size_t nvr) {
    PyObject *vrs = vr_list(vr, nvr);
    PyObject *result = vrs ? PyObject_CallMethod(c->slave, method, "O", vrs) : NULL;
    Py_XDECREF(vrs);
    if (!result) return NULL;
    PyObject *list = PySequence_List(result);
    Py_DECREF(result);
    if (list && (size_t)PyList_GET_SIZE(list) != nvr) {
        PyErr_Format(PyExc_ValueError, "%s returned %zd values for %zu value references", method,
                     PyList_GET_SIZE(list), nvr);
        Py_CLEAR(list);
    }
    return list;
}

/* The checks every value call starts with: the instance, its state, nvr = 0 (nothing to do), the
 * arguments. Returns -1 to go on, else the status to return. */
#define VALUE_CALL_CHECKS(function, type, set)                                                        \
    Instance *c = component;                                                                          \
    if (!c) return fmi2Error;                                                                         \
    if (!allowed(c, function, (set) ? SET_STATES : GET_STATES)) return fmi2Error;                     \
    if (nvr == 0) return fmi2OK;                                                                      \
    if (!check_values(c, function, vr, nvr, value, type, set)) return fmi2Error;

#define GETTER(Kind, ctype, type, method, convert)                                                    \
    EXPORT fmi2Status fmi2py_Get##Kind(fmi2Component component, const fmi2ValueReference vr[], size_t nvr, \
                                       ctype value[]) {                                               \
        VALUE_CALL_CHECKS("fmi2Get" #Kind, type, 0)                                                   \
        PyGILState_STATE gil = PyGILState_Ensure();                                                   \
        PyObject *list = get_values(c, method, vr, nvr);                                              \
        for (size_t i = 0; list && i < nvr; ++i) {                                                    \
            PyObject *item = PyList_GET_ITEM(list, (Py_ssize_t)i);                                    \
            convert;                                                                                  \
            if (PyErr_Occurred()) Py_CLEAR(list);                                                     \
        }                                                                                             \
        fmi2Status status = finish(c, list, fmi2OK, "fmi2Get" #Kind);                                 \
        Py_XDECREF(list);                                                                             \
        PyGILState_Release(gil);                                                                      \
        return status;                                                                                \
    }

static int to_int(PyObject *item, fmi2Integer *out) {
    long v = PyLong_AsLong(item);
    if (v == -1 && PyErr_Occurred()) return -1;
    if (v < INT_MIN || v > INT_MAX) {
        PyErr_Format(PyExc_OverflowError, "Integer value %ld does not fit fmi2Integer", v);
        return -1;
    }
    *out = (fmi2Integer)v;
    return 0;
}

GETTER(Integer, fmi2Integer, 'I', "get_integer", to_int(item, &value[i]))
GETTER(Boolean, fmi2Boolean, 'B', "get_boolean", { int t = PyObject_IsTrue(item); value[i] = t > 0 ? fmi2True : fmi2False; })

EXPORT fmi2Status fmi2py_GetString(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                                   fmi2String value[]) {
    VALUE_CALL_CHECKS("fmi2GetString", 'S', 0)
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *list = get_values(c, "get_string", vr, nvr);
    for (size_t i = 0; list && i < nvr; ++i) {
        PyObject *item = PyList_GET_ITEM(list, (Py_ssize_t)i);
        const char *text = PyUnicode_Check(item) ? PyUnicode_AsUTF8(item) : NULL;
        if (!text) {
            if (!PyErr_Occurred()) PyErr_SetString(PyExc_TypeError, "get_string returned a non-string");
            Py_CLEAR(list);
        } else {
            value[i] = text;
        }
    }
    if (list) Py_XSETREF(c->strings, Py_NewRef(list)); /* the buffers live until the next call */
    fmi2Status status = finish(c, list, fmi2OK, "fmi2GetString");
    Py_XDECREF(list);
    PyGILState_Release(gil);
    return status;
}

#define SETTER(Kind, ctype, type, method, make)                                                       \
    EXPORT fmi2Status fmi2py_Set##Kind(fmi2Component component, const fmi2ValueReference vr[], size_t nvr, \
                                       const ctype value[]) {                                         \
        VALUE_CALL_CHECKS("fmi2Set" #Kind, type, 1)                                                   \
        PyGILState_STATE gil = PyGILState_Ensure();                                                   \
        PyObject *vrs = vr_list(vr, nvr);                                                             \
        PyObject *values = vrs ? PyList_New((Py_ssize_t)nvr) : NULL;                                  \
        for (size_t i = 0; values && i < nvr; ++i) {                                                  \
            PyObject *item = make;                                                                    \
            if (!item) { Py_CLEAR(values); break; }                                                   \
            PyList_SET_ITEM(values, (Py_ssize_t)i, item);                                             \
        }                                                                                             \
        PyObject *result = values ? PyObject_CallMethod(c->slave, method, "OO", vrs, values) : NULL;  \
        fmi2Status status = finish(c, result, fmi2OK, "fmi2Set" #Kind);                               \
        Py_XDECREF(result);                                                                           \
        Py_XDECREF(values);                                                                           \
        Py_XDECREF(vrs);                                                                              \
        PyGILState_Release(gil);                                                                      \
        return status;                                                                                \
    }

static PyObject *string_item(const fmi2String value[], size_t i) {
    if (!value[i]) {
        PyErr_Format(PyExc_ValueError, "value[%zu] is NULL", i);
        return NULL;
    }
    return PyUnicode_DecodeUTF8(value[i], (Py_ssize_t)strlen(value[i]), "strict");
}

SETTER(Integer, fmi2Integer, 'I', "set_integer", PyLong_FromLong(value[i]))
SETTER(Boolean, fmi2Boolean, 'B', "set_boolean", PyBool_FromLong(value[i]))
SETTER(String, fmi2String, 'S', "set_string", string_item(value, i))

/* The Reals fast path. Hosts pass the same value-reference array at every step: the tuple of the
 * references and the slave's prepared accessor are made once per distinct array (compared with
 * memcmp), not once per call, and so are the checks of the references (their type, and the machine
 * states in which all of them may be read or written: one AND per call). A slave without
 * `real_reader`/`real_writer`, or whose accessor declines the references (returns None), is called
 * as above (`get_real(vrs)`, `set_real(vrs, values)`), so its errors and statuses are exactly those
 * of the general path. */
/* Take the array of a `(hook, array)` accessor: a C-contiguous buffer of doubles holding every
 * prepared value reference; then `plan` is the hook. Raises TypeError for anything else. */
static int in_place(Prepared *p) {
    PyObject *pair = p->plan;
    if (!PyTuple_Check(pair) || PyTuple_GET_SIZE(pair) != 2 || !PyCallable_Check(PyTuple_GET_ITEM(pair, 0))) {
        PyErr_SetString(PyExc_TypeError, "a prepared accessor is a callable or a (hook, array) pair");
        return -1;
    }
    if (PyObject_GetBuffer(PyTuple_GET_ITEM(pair, 1), &p->view, PyBUF_CONTIG | PyBUF_FORMAT) != 0) return -1;
    if (p->view.itemsize != (Py_ssize_t)sizeof(double) || !p->view.format || strcmp(p->view.format, "d") != 0) {
        PyBuffer_Release(&p->view);
        p->view.obj = NULL;
        PyErr_SetString(PyExc_TypeError, "the array of a prepared accessor must hold float64 values");
        return -1;
    }
    p->len = p->view.len / (Py_ssize_t)sizeof(double);
    for (size_t i = 0; i < p->n; ++i) {
        if ((Py_ssize_t)p->vr[i] >= p->len) {
            PyBuffer_Release(&p->view);
            p->view.obj = NULL;
            PyErr_Format(PyExc_IndexError, "value reference %u is outside the array of Reals", p->vr[i]);
            return -1;
        }
    }
    p->data = p->view.buf;
    p->plan = Py_NewRef(PyTuple_GET_ITEM(pair, 0));
    Py_DECREF(pair);
    return 0;
}

static int is_prepared(const Prepared *p, const fmi2ValueReference vr[], size_t nvr) {
    return p->vrs && p->n == nvr && memcmp(p->vr, vr, nvr * sizeof *vr) == 0;
}

/* Make the accessor of vr[0..nvr) (already checked by check_values). */
static int prepare(Instance *c, Prepared *p, PyObject *factory, const fmi2ValueReference vr[], size_t nvr,
                   unsigned states) {
    clear_prepared(p);
    fmi2ValueReference *copy = malloc(nvr * sizeof *vr);
    PyObject *vrs = copy ? PyTuple_New((Py_ssize_t)nvr) : NULL;
    if (!vrs) {
        free(copy);
        if (!PyErr_Occurred()) PyErr_NoMemory();
        return -1;
    }
    memcpy(copy, vr, nvr * sizeof *vr);
    for (size_t i = 0; i < nvr; ++i) {
        PyObject *item = PyLong_FromUnsignedLong(vr[i]);
        if (!item) { Py_DECREF(vrs); free(copy); return -1; }
        PyTuple_SET_ITEM(vrs, (Py_ssize_t)i, item);
    }
    PyObject *plan = NULL;
    PyObject *make = PyObject_GetAttr(c->slave, factory);
    if (make) {
        plan = PyObject_CallOneArg(make, vrs);
        Py_DECREF(make);
        if (!plan) { Py_DECREF(vrs); free(copy); return -1; }
        if (plan == Py_None) Py_CLEAR(plan);
    } else if (PyErr_ExceptionMatches(PyExc_AttributeError)) {
        PyErr_Clear(); /* a slave of plain pythonfmu: the general path */
    } else {
        Py_DECREF(vrs);
        free(copy);
        return -1;
    }
    p->vr = copy;
    p->n = nvr;
    p->vrs = vrs;
    p->plan = plan;
    p->states = states;
    if (plan && !PyCallable_Check(plan) && in_place(p) != 0) {
        clear_prepared(p); /* an accessor of neither form is the slave's bug */
        return -1;
    }
    return 0;
}

/* The checks of fmi2GetReal / fmi2SetReal; for the array prepared last (`prepared`: vr is that
 * array, already compared), one AND. 1 to go on. */
static int check_reals(Instance *c, const char *function, const Prepared *p, int prepared,
                       const fmi2ValueReference vr[], size_t nvr, const void *value, int set) {
    if (prepared && value && (p->states & (unsigned)c->state)) return 1;
    return check_values(c, function, vr, nvr, value, 'R', set);
}

EXPORT fmi2Status fmi2py_GetReal(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                                 fmi2Real value[]) {
    Instance *c = component;
    if (!c) return fmi2Error;
    if (!allowed(c, "fmi2GetReal", GET_STATES)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    int prepared = vr && is_prepared(&c->get_real, vr, nvr);
    if (!check_reals(c, "fmi2GetReal", &c->get_real, prepared, vr, nvr, value, 0)) return fmi2Error;
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *seq = NULL;
    int ready = prepared
                || prepare(c, &c->get_real, str_real_reader, vr, nvr, vrs_states(c, vr, nvr, 'R', 0)) == 0;
    if (ready && c->get_real.data) {
        /* in place: the hook, then the doubles straight from the slave's array */
        PyObject *owner = Py_NewRef(c->get_real.view.obj), *hook = Py_NewRef(c->get_real.plan);
        const double *data = c->get_real.data;
        PyObject *done = PyObject_CallNoArgs(hook);
        if (done)
            for (size_t i = 0; i < nvr; ++i) value[i] = data[vr[i]];
        Py_DECREF(hook);
        Py_DECREF(owner);
        fmi2Status status = finish(c, done, fmi2OK, "fmi2GetReal");
        Py_XDECREF(done);
        PyGILState_Release(gil);
        return status;
    }
    if (ready) {
        PyObject *plan = Py_XNewRef(c->get_real.plan);
        PyObject *result = plan ? PyObject_CallNoArgs(plan)
                                : PyObject_CallMethodOneArg(c->slave, str_get_real, c->get_real.vrs);
        Py_XDECREF(plan);
        seq = result ? PySequence_Fast(result, "get_real did not return a sequence") : NULL;
        Py_XDECREF(result);
    }
    if (seq && (size_t)PySequence_Fast_GET_SIZE(seq) != nvr) {
        PyErr_Format(PyExc_ValueError, "get_real returned %zd values for %zu value references",
                     PySequence_Fast_GET_SIZE(seq), nvr);
        Py_CLEAR(seq);
    }
    for (size_t i = 0; seq && i < nvr; ++i) {
        value[i] = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(seq, (Py_ssize_t)i));
        if (value[i] == -1.0 && PyErr_Occurred()) Py_CLEAR(seq);
    }
    fmi2Status status = finish(c, seq, fmi2OK, "fmi2GetReal");
    Py_XDECREF(seq);
    PyGILState_Release(gil);
    return status;
}

EXPORT fmi2Status fmi2py_SetReal(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                                 const fmi2Real value[]) {
    Instance *c = component;
    if (!c) return fmi2Error;
    if (!allowed(c, "fmi2SetReal", SET_STATES)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    int prepared = vr && is_prepared(&c->set_real, vr, nvr);
    if (!check_reals(c, "fmi2SetReal", &c->set_real, prepared, vr, nvr, value, 1)) return fmi2Error;
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *result = NULL;
    int ready = prepared
                || prepare(c, &c->set_real, str_real_writer, vr, nvr, vrs_states(c, vr, nvr, 'R', 1)) == 0;
    if (ready && c->set_real.data) {
        /* in place: the doubles straight into the slave's array, then the hook */
        PyObject *owner = Py_NewRef(c->set_real.view.obj), *hook = Py_NewRef(c->set_real.plan);
        double *data = c->set_real.data;
        for (size_t i = 0; i < nvr; ++i) data[vr[i]] = value[i];
        result = PyObject_CallNoArgs(hook);
        Py_DECREF(hook);
        Py_DECREF(owner);
    } else if (ready) {
        PyObject *values = PyList_New((Py_ssize_t)nvr);
        for (size_t i = 0; values && i < nvr; ++i) {
            PyObject *item = PyFloat_FromDouble(value[i]);
            if (!item) { Py_CLEAR(values); break; }
            PyList_SET_ITEM(values, (Py_ssize_t)i, item);
        }
        PyObject *plan = Py_XNewRef(c->set_real.plan);
        if (values)
            result = plan ? PyObject_CallOneArg(plan, values)
                          : PyObject_CallMethodObjArgs(c->slave, str_set_real, c->set_real.vrs, values, NULL);
        Py_XDECREF(plan);
        Py_XDECREF(values);
    }
    fmi2Status status = finish(c, result, fmi2OK, "fmi2SetReal");
    Py_XDECREF(result);
    PyGILState_Release(gil);
    return status;
}

/* ---------------------------------------------------------------------------------- FMU state */
/* An FMU state is a dict of named entries made by the slave (`_get_fmu_state`, fmus/common/slave.py)
 * plus the bridge's own two, the machine state and the FMU's time. Every state handed out is
 * recorded with its instance: a pointer that is not one of them is refused, never dereferenced. */
#define STATE_KEY "fmi2.state"
#define TIME_KEY "fmi2.time"
#define STATE_MASK (ST_ANY)

static int own_state(const Instance *c, fmi2FMUstate state) {
    for (size_t i = 0; i < c->n_fmu_states; ++i)
        if ((void *)c->fmu_states[i] == state) return 1;
    return 0;
}

static int record_state(Instance *c, PyObject *state) {
    if (c->n_fmu_states == c->cap_fmu_states) {
        size_t cap = c->cap_fmu_states ? 2 * c->cap_fmu_states : 8;
        PyObject **grown = realloc(c->fmu_states, cap * sizeof *grown);
        if (!grown) { PyErr_NoMemory(); return -1; }
        c->fmu_states = grown;
        c->cap_fmu_states = cap;
    }
    c->fmu_states[c->n_fmu_states++] = state;
    return 0;
}

/* Hand `made` (a new reference, or NULL) out as *state: a new record when *state is NULL, else the
 * recorded state *state takes its content. */
static int hand_out(Instance *c, PyObject *made, fmi2FMUstate *state) {
    if (!made) return -1;
    if (!PyDict_Check(made)) {
        PyErr_SetString(PyExc_TypeError, "the slave's FMU state is not a dict");
        Py_DECREF(made);
        return -1;
    }
    if (*state) { /* checked by the caller: one of ours */
        PyObject *old = *state;
        PyDict_Clear(old);
        int rc = PyDict_Update(old, made);
        Py_DECREF(made);
        return rc;
    }
    if (record_state(c, made) != 0) { Py_DECREF(made); return -1; }
    *state = made;
    return 0;
}

/* The checks of a call that takes a state pointer: the instance's state, NULL, one of ours. */
static int check_state_arg(const Instance *c, const char *function, fmi2FMUstate state, int may_be_null) {
    if (!allowed(c, function, STATE_MASK)) return 0;
    if (!state && !may_be_null) { refuse(c, "%s: the FMU state is NULL", function); return 0; }
    if (state && !own_state(c, state)) {
        refuse(c, "%s: %p is no FMU state of this instance (made by fmi2GetFMUstate or fmi2DeSerializeFMUstate "
               "and not freed)", function, state);
        return 0;
    }
    return 1;
}

EXPORT fmi2Status fmi2py_GetFMUstate(fmi2Component component, fmi2FMUstate *state) {
    Instance *c = component;
    if (!c) return fmi2Error;
    if (!allowed(c, "fmi2GetFMUstate", ST_ANY & ~ST_ERROR)) return fmi2Error;
    if (!state) return refuse(c, "fmi2GetFMUstate: FMUstate (the out-pointer) is NULL");
    if (!check_state_arg(c, "fmi2GetFMUstate", *state, 1)) return fmi2Error;
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *made = PyObject_CallMethod(c->slave, "_get_fmu_state", NULL);
    if (made && PyDict_Check(made)) {
        PyObject *machine = PyLong_FromLong(c->state), *time = PyFloat_FromDouble(c->time);
        if (!machine || !time || PyDict_SetItemString(made, STATE_KEY, machine) != 0
            || PyDict_SetItemString(made, TIME_KEY, time) != 0)
            Py_CLEAR(made);
        Py_XDECREF(machine);
        Py_XDECREF(time);
    }
    int rc = hand_out(c, made, state);
    fmi2Status status = finish(c, rc == 0 ? Py_None : NULL, fmi2OK, "fmi2GetFMUstate");
    PyGILState_Release(gil);
    return status;
}

/* The bridge's entries of a state: a machine state the state may be restored into, a finite time. */
static int bridge_entries(PyObject *state, int *machine, double *time) {
    PyObject *m = PyDict_GetItemString(state, STATE_KEY), *t = PyDict_GetItemString(state, TIME_KEY);
    if (!m || !t || !PyLong_CheckExact(m) || !PyFloat_CheckExact(t)) {
        PyErr_SetString(PyExc_ValueError, "the FMU state has no machine state or time");
        return -1;
    }
    long value = PyLong_AsLong(m);
    *time = PyFloat_AS_DOUBLE(t);
    if (value == -1 && PyErr_Occurred()) return -1;
    if (!(value == ST_INSTANTIATED || value == ST_INIT || value == ST_STEP_COMPLETE || value == ST_STEP_FAILED
          || value == ST_TERMINATED) || !isfinite(*time)) {
        PyErr_Format(PyExc_ValueError, "the FMU state holds an impossible machine state (%ld) or time (%g)", value,
                     *time);
        return -1;
    }
    *machine = (int)value;
    return 0;
}

EXPORT fmi2Status fmi2py_SetFMUstate(fmi2Component component, fmi2FMUstate state) {
    Instance *c = component;
    if (!c) return fmi2Error;
    if (!check_state_arg(c, "fmi2SetFMUstate", state, 0)) return fmi2Error;
    PyGILState_STATE gil = PyGILState_Ensure();
    int machine = 0;
    double time = 0.0;
    PyObject *result = NULL;
    if (bridge_entries(state, &machine, &time) == 0)
        result = PyObject_CallMethod(c->slave, "_set_fmu_state", "O", (PyObject *)state);
    fmi2Status status = finish(c, result, fmi2OK, "fmi2SetFMUstate");
    if (result) { /* the slave is the state's; a refused state left it as it was */
        c->state = machine;
        c->time = time;
    }
    Py_XDECREF(result);
    PyGILState_Release(gil);
    return status;
}

EXPORT fmi2Status fmi2py_FreeFMUstate(fmi2Component component, fmi2FMUstate *state) {
    Instance *c = component;
    if (!c) return fmi2Error;
    if (!state) return refuse(c, "fmi2FreeFMUstate: FMUstate (the pointer to the state) is NULL");
    if (!*state) return fmi2OK; /* nothing to free */
    if (!check_state_arg(c, "fmi2FreeFMUstate", *state, 0)) return fmi2Error;
    PyGILState_STATE gil = PyGILState_Ensure();
    for (size_t i = 0; i < c->n_fmu_states; ++i) {
        if ((void *)c->fmu_states[i] == *state) {
            c->fmu_states[i] = c->fmu_states[--c->n_fmu_states];
            break;
        }
    }
    Py_DECREF((PyObject *)*state);
    *state = NULL;
    PyGILState_Release(gil);
    return fmi2OK;
}

/* The serialized form of `state` (fmus/common/state_format.py), or NULL with an exception. */
static PyObject *state_bytes(Instance *c, fmi2FMUstate state) {
    PyObject *bytes = PyObject_CallMethod(c->slave, "_fmu_state_to_bytes", "Os", (PyObject *)state, c->guid);
    if (bytes && !PyBytes_Check(bytes)) {
        PyErr_SetString(PyExc_TypeError, "_fmu_state_to_bytes did not return bytes");
        Py_CLEAR(bytes);
    }
    return bytes;
}

/* Only a slave class that declares a data-only state format may serialize (a plain pythonfmu slave
 * would pickle: its bytes could run code when read back). */
static int serializable(Instance *c, const char *function) {
    PyObject *format = PyObject_GetAttrString(c->slave, "FMU_STATE_FORMAT");
    if (!format) PyErr_Clear();
    int ok = format != NULL && PyLong_Check(format);
    Py_XDECREF(format);
    if (!ok) refuse(c, "%s: this FMU's slave class declares no data-only state format (FMU_STATE_FORMAT)", function);
    return ok;
}

EXPORT fmi2Status fmi2py_SerializedFMUstateSize(fmi2Component component, fmi2FMUstate state, size_t *size) {
    Instance *c = component;
    if (!c) return fmi2Error;
    if (!check_state_arg(c, "fmi2SerializedFMUstateSize", state, 0)) return fmi2Error;
    if (!size) return refuse(c, "fmi2SerializedFMUstateSize: size (the out-pointer) is NULL");
    PyGILState_STATE gil = PyGILState_Ensure();
    fmi2Status status = fmi2Error;
    if (serializable(c, "fmi2SerializedFMUstateSize")) {
        PyObject *bytes = state_bytes(c, state);
        if (bytes) *size = (size_t)PyBytes_GET_SIZE(bytes);
        status = finish(c, bytes, fmi2OK, "fmi2SerializedFMUstateSize");
        Py_XDECREF(bytes);
    }
    PyGILState_Release(gil);
    return status;
}

EXPORT fmi2Status fmi2py_SerializeFMUstate(fmi2Component component, fmi2FMUstate state, fmi2Byte out[],
                                           size_t size) {
    Instance *c = component;
    if (!c) return fmi2Error;
    if (!check_state_arg(c, "fmi2SerializeFMUstate", state, 0)) return fmi2Error;
    if (!out) return refuse(c, "fmi2SerializeFMUstate: serializedState (the buffer) is NULL");
    PyGILState_STATE gil = PyGILState_Ensure();
    fmi2Status status = fmi2Error;
    if (serializable(c, "fmi2SerializeFMUstate")) {
        PyObject *bytes = state_bytes(c, state);
        if (bytes && (size_t)PyBytes_GET_SIZE(bytes) > size) {
            PyErr_Format(PyExc_ValueError, "a buffer of %zu bytes for a state of %zd bytes (fmi2SerializedFMUstateSize)",
                         size, PyBytes_GET_SIZE(bytes));
            Py_CLEAR(bytes);
        }
        if (bytes) memcpy(out, PyBytes_AS_STRING(bytes), (size_t)PyBytes_GET_SIZE(bytes));
        status = finish(c, bytes, fmi2OK, "fmi2SerializeFMUstate");
        Py_XDECREF(bytes);
    }
    PyGILState_Release(gil);
    return status;
}

EXPORT fmi2Status fmi2py_DeSerializeFMUstate(fmi2Component component, const fmi2Byte serialized[], size_t size,
                                             fmi2FMUstate *state) {
    Instance *c = component;
    if (!c) return fmi2Error;
    if (!allowed(c, "fmi2DeSerializeFMUstate", STATE_MASK)) return fmi2Error;
    if (!serialized) return refuse(c, "fmi2DeSerializeFMUstate: serializedState (the bytes) is NULL");
    if (!state) return refuse(c, "fmi2DeSerializeFMUstate: FMUstate (the out-pointer) is NULL");
    if (size > (size_t)PY_SSIZE_T_MAX) return refuse(c, "fmi2DeSerializeFMUstate: size %zu is impossible", size);
    if (!check_state_arg(c, "fmi2DeSerializeFMUstate", *state, 1)) return fmi2Error;
    PyGILState_STATE gil = PyGILState_Ensure();
    fmi2Status status = fmi2Error;
    if (serializable(c, "fmi2DeSerializeFMUstate")) {
        PyObject *bytes = PyBytes_FromStringAndSize(serialized, (Py_ssize_t)size);
        PyObject *made = bytes ? PyObject_CallMethod(c->slave, "_fmu_state_from_bytes", "Os", bytes, c->guid) : NULL;
        int machine;
        double time;
        if (made && (!PyDict_Check(made) || bridge_entries(made, &machine, &time) != 0)) {
            if (!PyErr_Occurred()) PyErr_SetString(PyExc_TypeError, "_fmu_state_from_bytes did not return a dict");
            Py_CLEAR(made);
        }
        int rc = hand_out(c, made, state);
        status = finish(c, rc == 0 ? Py_None : NULL, fmi2OK, "fmi2DeSerializeFMUstate");
        Py_XDECREF(bytes);
    }
    PyGILState_Release(gil);
    return status;
}

/* ---------------------------------------------------------------------------------- the rest */
static fmi2Status unsupported(fmi2Component component, const char *function) {
    Instance *c = component;
    if (!c) return fmi2Error;
    log_formatted(c, fmi2Error, "%s is not supported by this FMU (see its modelDescription.xml)", function);
    return fmi2Error;
}

EXPORT fmi2Status fmi2py_GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                                  const fmi2ValueReference z[], size_t nz, const fmi2Real dv[],
                                                  fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}

EXPORT fmi2Status fmi2py_SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                                 const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives");
}

EXPORT fmi2Status fmi2py_GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                                  const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives");
}

EXPORT fmi2Status fmi2py_CancelStep(fmi2Component c) {
    return unsupported(c, "fmi2CancelStep (doStep is never asynchronous)");
}

#define STATUS_STATES (ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED)

/* Status kinds with no value here (no asynchronous doStep): fmi2Discard, as FMI 2.0 says. */
#define NO_STATUS(Kind, ctype)                                                                     \
    EXPORT fmi2Status fmi2py_Get##Kind##Status(fmi2Component component, const fmi2StatusKind s, ctype *value) { \
        Instance *c = component;                                                                   \
        (void)s;                                                                                   \
        if (!c) return fmi2Error;                                                                  \
        if (!allowed(c, "fmi2Get" #Kind "Status", STATUS_STATES)) return fmi2Error;                \
        if (!value) return refuse(c, "fmi2Get" #Kind "Status: value (the out-pointer) is NULL");   \
        return fmi2Discard;                                                                        \
    }
NO_STATUS(, fmi2Status)
NO_STATUS(Integer, fmi2Integer)
NO_STATUS(String, fmi2String)

EXPORT fmi2Status fmi2py_GetRealStatus(fmi2Component component, const fmi2StatusKind s, fmi2Real *value) {
    Instance *c = component;
    if (!c) return fmi2Error;
    if (!allowed(c, "fmi2GetRealStatus", STATUS_STATES)) return fmi2Error;
    if (!value) return refuse(c, "fmi2GetRealStatus: value (the out-pointer) is NULL");
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = c->time;
    return fmi2OK;
}

EXPORT fmi2Status fmi2py_GetBooleanStatus(fmi2Component component, const fmi2StatusKind s, fmi2Boolean *value) {
    Instance *c = component;
    if (!c) return fmi2Error;
    if (!allowed(c, "fmi2GetBooleanStatus", STATUS_STATES)) return fmi2Error;
    if (!value) return refuse(c, "fmi2GetBooleanStatus: value (the out-pointer) is NULL");
    if (s != fmi2Terminated) return fmi2Discard;
    *value = fmi2False; /* the slaves never ask the master to stop */
    return fmi2OK;
}
