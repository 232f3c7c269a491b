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
} Prepared;

typedef struct {
    char *name;
    fmi2CallbackFunctions callbacks;
    int logging_on;
    char **categories;
    size_t n_categories;
    PyObject *cls;       /* the slave class */
    PyObject *slave;     /* the slave instance */
    PyObject *strings;   /* keeps the buffers of the last fmi2GetString alive */
    PyObject *init_kwargs;
    double last_successful_time;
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
}

static void free_instance(Instance *c) {
    if (!c) return;
    for (size_t i = 0; i < c->n_categories; ++i) free(c->categories[i]);
    free(c->categories);
    free(c->name);
    free(c);
}

EXPORT fmi2Component fmi2py_Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                        fmi2String resources, const fmi2CallbackFunctions *functions,
                                        fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance *c = calloc(1, sizeof *c);
    if (!c) return NULL;
    c->name = strdup(instanceName ? instanceName : "");
    if (functions) c->callbacks = *functions;
    c->logging_on = loggingOn ? 1 : 0;
    c->last_successful_time = 0.0;
    if (fmuType != fmi2CoSimulation) {
        log_formatted(c, fmi2Error, "fmi2Instantiate: this FMU supports co-simulation only");
        free_instance(c);
        return NULL;
    }
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *load = PyDict_GetItemString(boot_namespace, "load_slave_class");
    c->cls = load ? PyObject_CallFunction(load, "ss", resources, fmuGUID ? fmuGUID : "") : NULL;
    if (c->cls) {
        c->init_kwargs = Py_BuildValue("{s:s,s:s,s:O}", "instance_name", c->name, "resources", resources,
                                       "visible", visible ? Py_True : Py_False);
        PyObject *args = PyTuple_New(0);
        c->slave = c->init_kwargs ? PyObject_Call(c->cls, args, c->init_kwargs) : NULL;
        Py_XDECREF(args);
    }
    if (!c->slave) {
        log_exception(c, "fmi2Instantiate");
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
    for (size_t i = 0; i < c->n_categories; ++i) free(c->categories[i]);
    free(c->categories);
    c->categories = NULL;
    c->n_categories = 0;
    c->logging_on = loggingOn ? 1 : 0;
    if (nCategories > 0 && categories) {
        c->categories = calloc(nCategories, sizeof *c->categories);
        if (!c->categories) return fmi2Error;
        for (size_t i = 0; i < nCategories; ++i) c->categories[i] = strdup(categories[i] ? categories[i] : "");
        c->n_categories = nCategories;
    }
    return fmi2OK;
}

/* A method call without arguments whose result is ignored. */
static fmi2Status call_method(Instance *c, const char *function, const char *method) {
    if (!c) return fmi2Error;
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
    c->last_successful_time = startTime;
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *result = PyObject_CallMethod(c->slave, "setup_experiment", "(dNN)", startTime,
                                           stopTimeDefined ? PyFloat_FromDouble(stopTime) : Py_NewRef(Py_None),
                                           toleranceDefined ? PyFloat_FromDouble(tolerance) : Py_NewRef(Py_None));
    fmi2Status status = finish(c, result, fmi2OK, "fmi2SetupExperiment");
    Py_XDECREF(result);
    PyGILState_Release(gil);
    return status;
}

EXPORT fmi2Status fmi2py_EnterInitializationMode(fmi2Component c) {
    return call_method(c, "fmi2EnterInitializationMode", "enter_initialization_mode");
}

EXPORT fmi2Status fmi2py_ExitInitializationMode(fmi2Component c) {
    return call_method(c, "fmi2ExitInitializationMode", "exit_initialization_mode");
}

EXPORT fmi2Status fmi2py_Terminate(fmi2Component c) {
    return call_method(c, "fmi2Terminate", "terminate");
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
        c->last_successful_time = 0.0;
        status = finish(c, fresh, fmi2OK, "fmi2Reset");
    } else {
        log_exception(c, "fmi2Reset");
        status = fmi2Error;
    }
    PyGILState_Release(gil);
    return status;
}

EXPORT fmi2Status fmi2py_DoStep(fmi2Component component, fmi2Real currentCommunicationPoint,
                                fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    Instance *c = component;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!c) return fmi2Error;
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
    if (status <= fmi2Warning) c->last_successful_time = currentCommunicationPoint + communicationStepSize;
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

#define GETTER(Kind, ctype, method, convert)                                                          \
    EXPORT fmi2Status fmi2py_Get##Kind(fmi2Component component, const fmi2ValueReference vr[], size_t nvr, \
                                       ctype value[]) {                                               \
        Instance *c = component;                                                                      \
        if (!c) return fmi2Error;                                                                     \
        if (nvr == 0) return fmi2OK;                                                                  \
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

GETTER(Integer, fmi2Integer, "get_integer", to_int(item, &value[i]))
GETTER(Boolean, fmi2Boolean, "get_boolean", { int t = PyObject_IsTrue(item); value[i] = t > 0 ? fmi2True : fmi2False; })

EXPORT fmi2Status fmi2py_GetString(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                                   fmi2String value[]) {
    Instance *c = component;
    if (!c) return fmi2Error;
    if (nvr == 0) return fmi2OK;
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

#define SETTER(Kind, ctype, method, make)                                                             \
    EXPORT fmi2Status fmi2py_Set##Kind(fmi2Component component, const fmi2ValueReference vr[], size_t nvr, \
                                       const ctype value[]) {                                         \
        Instance *c = component;                                                                      \
        if (!c) return fmi2Error;                                                                     \
        if (nvr == 0) return fmi2OK;                                                                  \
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

SETTER(Integer, fmi2Integer, "set_integer", PyLong_FromLong(value[i]))
SETTER(Boolean, fmi2Boolean, "set_boolean", PyBool_FromLong(value[i]))
SETTER(String, fmi2String, "set_string", PyUnicode_DecodeUTF8(value[i] ? value[i] : "", (Py_ssize_t)strlen(value[i] ? value[i] : ""), "strict"))

/* The Reals fast path. Hosts pass the same value-reference array at every step: the tuple of the
 * references and the slave's prepared accessor are made once per distinct array (compared with
 * memcmp), not once per call. A slave without `real_reader`/`real_writer`, or whose accessor
 * declines the references (returns None), is called as above (`get_real(vrs)`, `set_real(vrs,
 * values)`), so its errors and statuses are exactly those of the general path. */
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

static int prepare(Instance *c, Prepared *p, PyObject *factory, const fmi2ValueReference vr[], size_t nvr) {
    if (p->vrs && p->n == nvr && memcmp(p->vr, vr, nvr * sizeof *vr) == 0) return 0;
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
    if (plan && !PyCallable_Check(plan) && in_place(p) != 0) {
        clear_prepared(p); /* an accessor of neither form is the slave's bug */
        return -1;
    }
    return 0;
}

EXPORT fmi2Status fmi2py_GetReal(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                                 fmi2Real value[]) {
    Instance *c = component;
    if (!c) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *seq = NULL;
    if (prepare(c, &c->get_real, str_real_reader, vr, nvr) == 0 && c->get_real.data) {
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
    if (!PyErr_Occurred()) {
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
    if (nvr == 0) return fmi2OK;
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *result = NULL;
    if (prepare(c, &c->set_real, str_real_writer, vr, nvr) == 0 && c->set_real.data) {
        /* in place: the doubles straight into the slave's array, then the hook */
        PyObject *owner = Py_NewRef(c->set_real.view.obj), *hook = Py_NewRef(c->set_real.plan);
        double *data = c->set_real.data;
        for (size_t i = 0; i < nvr; ++i) data[vr[i]] = value[i];
        result = PyObject_CallNoArgs(hook);
        Py_DECREF(hook);
        Py_DECREF(owner);
    } else if (!PyErr_Occurred()) {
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
EXPORT fmi2Status fmi2py_GetFMUstate(fmi2Component component, fmi2FMUstate *state) {
    Instance *c = component;
    if (!c || !state) return fmi2Error;
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *result = PyObject_CallMethod(c->slave, "_get_fmu_state", NULL);
    fmi2Status status = finish(c, result, fmi2OK, "fmi2GetFMUstate");
    if (result) {
        Py_XDECREF((PyObject *)*state); /* a state given back is overwritten */
        *state = result;
    }
    PyGILState_Release(gil);
    return status;
}

EXPORT fmi2Status fmi2py_SetFMUstate(fmi2Component component, fmi2FMUstate state) {
    Instance *c = component;
    if (!c || !state) return fmi2Error;
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *result = PyObject_CallMethod(c->slave, "_set_fmu_state", "O", (PyObject *)state);
    fmi2Status status = finish(c, result, fmi2OK, "fmi2SetFMUstate");
    Py_XDECREF(result);
    PyGILState_Release(gil);
    return status;
}

EXPORT fmi2Status fmi2py_FreeFMUstate(fmi2Component component, fmi2FMUstate *state) {
    if (!component || !state) return fmi2Error;
    PyGILState_STATE gil = PyGILState_Ensure();
    Py_XDECREF((PyObject *)*state);
    *state = NULL;
    PyGILState_Release(gil);
    return fmi2OK;
}

static PyObject *state_bytes(Instance *c, fmi2FMUstate state) {
    PyObject *bytes = PyObject_CallMethod(c->cls, "_fmu_state_to_bytes", "O", (PyObject *)state);
    if (bytes && !PyBytes_Check(bytes)) {
        PyErr_SetString(PyExc_TypeError, "_fmu_state_to_bytes did not return bytes");
        Py_CLEAR(bytes);
    }
    return bytes;
}

EXPORT fmi2Status fmi2py_SerializedFMUstateSize(fmi2Component component, fmi2FMUstate state, size_t *size) {
    Instance *c = component;
    if (!c || !state || !size) return fmi2Error;
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *bytes = state_bytes(c, state);
    if (bytes) *size = (size_t)PyBytes_GET_SIZE(bytes);
    fmi2Status status = finish(c, bytes, fmi2OK, "fmi2SerializedFMUstateSize");
    Py_XDECREF(bytes);
    PyGILState_Release(gil);
    return status;
}

EXPORT fmi2Status fmi2py_SerializeFMUstate(fmi2Component component, fmi2FMUstate state, fmi2Byte out[],
                                           size_t size) {
    Instance *c = component;
    if (!c || !state || !out) return fmi2Error;
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *bytes = state_bytes(c, state);
    if (bytes && (size_t)PyBytes_GET_SIZE(bytes) > size) {
        PyErr_Format(PyExc_ValueError, "buffer of %zu bytes for a state of %zd bytes", size, PyBytes_GET_SIZE(bytes));
        Py_CLEAR(bytes);
    }
    if (bytes) memcpy(out, PyBytes_AS_STRING(bytes), (size_t)PyBytes_GET_SIZE(bytes));
    fmi2Status status = finish(c, bytes, fmi2OK, "fmi2SerializeFMUstate");
    Py_XDECREF(bytes);
    PyGILState_Release(gil);
    return status;
}

EXPORT fmi2Status fmi2py_DeSerializeFMUstate(fmi2Component component, const fmi2Byte serialized[], size_t size,
                                             fmi2FMUstate *state) {
    Instance *c = component;
    if (!c || !serialized || !state) return fmi2Error;
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *bytes = PyBytes_FromStringAndSize(serialized, (Py_ssize_t)size);
    PyObject *result = bytes ? PyObject_CallMethod(c->cls, "_fmu_state_from_bytes", "O", bytes) : NULL;
    fmi2Status status = finish(c, result, fmi2OK, "fmi2DeSerializeFMUstate");
    if (result) {
        Py_XDECREF((PyObject *)*state);
        *state = result;
    }
    Py_XDECREF(bytes);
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

/* Status kinds with no value here (no asynchronous doStep): fmi2Discard, as FMI 2.0 says. */
#define NO_STATUS(Kind, ctype)                                                                     \
    EXPORT fmi2Status fmi2py_Get##Kind##Status(fmi2Component c, const fmi2StatusKind s, ctype *value) { \
        (void)s;                                                                                   \
        (void)value;                                                                               \
        return c ? fmi2Discard : fmi2Error;                                                        \
    }
NO_STATUS(, fmi2Status)
NO_STATUS(Integer, fmi2Integer)
NO_STATUS(String, fmi2String)

EXPORT fmi2Status fmi2py_GetRealStatus(fmi2Component component, const fmi2StatusKind s, fmi2Real *value) {
    Instance *c = component;
    if (!c || !value) return fmi2Error;
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = c->last_successful_time;
    return fmi2OK;
}

EXPORT fmi2Status fmi2py_GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    if (!c || !value) return fmi2Error;
    if (s != fmi2Terminated) return fmi2Discard;
    *value = fmi2False; /* the slaves never ask the master to stop */
    return fmi2OK;
}
