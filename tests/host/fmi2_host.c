/*
 * fmi2_host: a minimal FMI 2.0 co-simulation importer, written to prove that our FMUs run in a
 * host that is not a Python program (this executable does not link libpython).
 *
 * Usage:
 *   fmi2_host <unzipped_fmu_dir> <model_identifier> <guid> <step> <n_steps>
 *             [--start t0] [--set vr=value ...] [--input vr=a:b ...] [--out vr ...] [--global]
 *             [--end terminate|free|dlclose|none]
 *
 *   --set vr=value  fmi2SetReal before enterInitializationMode (parameters, initial inputs)
 *   --input vr=a:b  before doStep number k (k = 0 .. n_steps-1): fmi2SetReal(vr, a + b * k)
 *   --out vr        Real output to read after initialisation and after every step
 *   --global        dlopen the binary with RTLD_GLOBAL instead of RTLD_LOCAL (what most hosts use)
 *   --end ...       how far the orderly end goes before `main` returns: `dlclose` (default:
 *                   fmi2Terminate, fmi2FreeInstance, dlclose), `free` (no dlclose), `terminate`
 *                   (no fmi2FreeInstance either) or `none` (return right after the last step)
 *
 * Call sequence: dlopen(<dir>/binaries/linux64/<id>.so) -> fmi2Instantiate(resource location as
 * a file:// URI) -> set -> fmi2SetupExperiment -> fmi2EnterInitializationMode ->
 * fmi2ExitInitializationMode -> get -> (set inputs, fmi2DoStep, get)* -> fmi2Terminate ->
 * fmi2FreeInstance -> dlclose -> return from main.  t_k = t0 + k * step (not accumulated).
 * It calls nothing but FMI 2.0 functions, as any real host does.
 *
 * Output on stdout: one line per communication point, "t v1 v2 ..." printed with %.17g (exact
 * round trip of IEEE doubles).  FMU log messages go to stderr.
 *
 * Exit codes: 0 ok, 2 usage, 3 dlopen failed, 4 dlsym failed, 5 fmi2Instantiate returned NULL,
 * 6 an FMI call returned fmi2Fatal/fmi2Discard/fmi2Pending, 8 an FMI call returned fmi2Error,
 * 7 the process received
 * SIGABRT/SIGSEGV inside the FMU (e.g. "Fatal Python error" of an embedded interpreter that
 * cannot start): reported with the FMI call that was running, instead of dying of the signal.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <limits.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fmi2Functions.h"

#define MAX_VARS 256

enum { EXIT_USAGE = 2, EXIT_DLOPEN = 3, EXIT_DLSYM = 4, EXIT_INSTANTIATE = 5, EXIT_STATUS = 6, EXIT_ERROR = 8,
       EXIT_SIGNAL = 7 };

static volatile const char *current_call = "startup";

static void on_fatal_signal(int sig) {
    /* async-signal-safe: write + _exit only */
    char buf[512];
    const char *name = sig == SIGABRT ? "SIGABRT" : sig == SIGSEGV ? "SIGSEGV" : "a fatal signal";
    int n = snprintf(buf, sizeof buf,
                     "fmi2_host: the FMU terminated the process with %s during %s "
                     "(see the FMU's messages above)\n", name, (const char *)current_call);
    if (n > 0) {
        ssize_t ignored = write(STDERR_FILENO, buf, (size_t)n);
        (void)ignored;
    }
    _exit(EXIT_SIGNAL);
}

static const char *status_name(fmi2Status s) {
    switch (s) {
    case fmi2OK: return "fmi2OK";
    case fmi2Warning: return "fmi2Warning";
    case fmi2Discard: return "fmi2Discard";
    case fmi2Error: return "fmi2Error";
    case fmi2Fatal: return "fmi2Fatal";
    case fmi2Pending: return "fmi2Pending";
    }
    return "unknown status";
}

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env;
    va_list args;
    va_start(args, message);
    fprintf(stderr, "[%s] %s %s: ", status_name(status), instance ? instance : "?",
            category ? category : "");
    vfprintf(stderr, message ? message : "", args);
    fputc('\n', stderr);
    va_end(args);
}

static void *load(void *lib, const char *name) {
    void *sym = dlsym(lib, name);
    if (!sym) {
        fprintf(stderr, "fmi2_host: dlsym(%s) failed: %s\n", name, dlerror());
        exit(EXIT_DLSYM);
    }
    return sym;
}

/* "file://" + absolute path, percent-encoding everything but unreserved characters and '/'. */
static void file_uri(const char *path, char *out, size_t size) {
    static const char hex[] = "0123456789ABCDEF";
    size_t j = (size_t)snprintf(out, size, "file://");
    for (const unsigned char *p = (const unsigned char *)path; *p && j + 4 < size; ++p) {
        if ((*p >= 'A' && *p <= 'Z') || (*p >= 'a' && *p <= 'z') || (*p >= '0' && *p <= '9') ||
            strchr("-._~/", *p)) {
            out[j++] = (char)*p;
        } else {
            out[j++] = '%';
            out[j++] = hex[*p >> 4];
            out[j++] = hex[*p & 15];
        }
    }
    out[j] = '\0';
}

static void usage(void) {
    fprintf(stderr, "usage: fmi2_host <unzipped_fmu_dir> <model_identifier> <guid> <step> <n_steps> "
                    "[--start t0] [--set vr=value ...] [--input vr=a:b ...] [--out vr ...] [--global] "
                    "[--end terminate|free|dlclose|none]\n");
    exit(EXIT_USAGE);
}

static double parse_double(const char *s) {
    char *end;
    double v = strtod(s, &end);
    if (end == s || *end) {
        fprintf(stderr, "fmi2_host: not a number: '%s'\n", s);
        exit(EXIT_USAGE);
    }
    return v;
}

static unsigned long parse_vr(const char *s, const char **rest) {
    char *end;
    unsigned long v = strtoul(s, &end, 10);
    if (end == s) {
        fprintf(stderr, "fmi2_host: not a value reference: '%s'\n", s);
        exit(EXIT_USAGE);
    }
    *rest = end;
    return v;
}

static fmi2Component instance;
static fmi2FreeInstanceTYPE *p_free;

static void check(fmi2Status s, const char *call) {
    if (s == fmi2OK || s == fmi2Warning) return;
    fprintf(stderr, "fmi2_host: %s returned %s\n", call, status_name(s));
    if (s != fmi2Fatal && p_free) {
        current_call = "fmi2FreeInstance";
        p_free(instance);
    }
    exit(s == fmi2Error ? EXIT_ERROR : EXIT_STATUS);
}

int main(int argc, char **argv) {
    if (argc < 6) usage();
    const char *dir = argv[1], *id = argv[2], *guid = argv[3];
    double step = parse_double(argv[4]);
    long n_steps = strtol(argv[5], NULL, 10);
    double t0 = 0.0;

    fmi2ValueReference set_vr[MAX_VARS], in_vr[MAX_VARS], out_vr[MAX_VARS];
    double set_val[MAX_VARS], in_a[MAX_VARS], in_b[MAX_VARS];
    size_t n_set = 0, n_in = 0, n_out = 0;
    int dl_scope = RTLD_LOCAL;
    const char *end_at = "dlclose";
    for (int i = 6; i < argc; ++i) {
        const char *opt = argv[i];
        if (!strcmp(opt, "--global")) {
            dl_scope = RTLD_GLOBAL;
            continue;
        }
        if (i + 1 >= argc) usage();
        const char *arg = argv[++i], *rest;
        if (!strcmp(opt, "--end")) {
            if (strcmp(arg, "terminate") && strcmp(arg, "free") && strcmp(arg, "dlclose") && strcmp(arg, "none"))
                usage();
            end_at = arg;
        } else if (!strcmp(opt, "--start")) {
            t0 = parse_double(arg);
        } else if (!strcmp(opt, "--set") && n_set < MAX_VARS) {
            set_vr[n_set] = (fmi2ValueReference)parse_vr(arg, &rest);
            if (*rest != '=') usage();
            set_val[n_set++] = parse_double(rest + 1);
        } else if (!strcmp(opt, "--input") && n_in < MAX_VARS) {
            in_vr[n_in] = (fmi2ValueReference)parse_vr(arg, &rest);
            if (*rest != '=') usage();
            char buf[128];
            snprintf(buf, sizeof buf, "%s", rest + 1);
            char *colon = strchr(buf, ':');
            if (!colon) usage();
            *colon = '\0';
            in_a[n_in] = parse_double(buf);
            in_b[n_in++] = parse_double(colon + 1);
        } else if (!strcmp(opt, "--out") && n_out < MAX_VARS) {
            out_vr[n_out++] = (fmi2ValueReference)parse_vr(arg, &rest);
            if (*rest) usage();
        } else {
            usage();
        }
    }

    signal(SIGABRT, on_fatal_signal);
    signal(SIGSEGV, on_fatal_signal);

    char abs_dir[PATH_MAX], lib_path[PATH_MAX + 512], resources[PATH_MAX + 16], uri[3 * PATH_MAX + 64];
    if (!realpath(dir, abs_dir)) {
        fprintf(stderr, "fmi2_host: no such directory: %s\n", dir);
        return EXIT_USAGE;
    }
    snprintf(lib_path, sizeof lib_path, "%s/binaries/linux64/%s.so", abs_dir, id);
    snprintf(resources, sizeof resources, "%s/resources", abs_dir);
    file_uri(resources, uri, sizeof uri);

    current_call = "dlopen";
    void *lib = dlopen(lib_path, RTLD_NOW | dl_scope);
    if (!lib) {
        fprintf(stderr, "fmi2_host: dlopen failed: %s\n", dlerror());
        return EXIT_DLOPEN;
    }

    fmi2InstantiateTYPE *p_instantiate = load(lib, "fmi2Instantiate");
    p_free = load(lib, "fmi2FreeInstance");
    fmi2SetupExperimentTYPE *p_setup = load(lib, "fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE *p_enter = load(lib, "fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE *p_exit = load(lib, "fmi2ExitInitializationMode");
    fmi2SetRealTYPE *p_set = load(lib, "fmi2SetReal");
    fmi2GetRealTYPE *p_get = load(lib, "fmi2GetReal");
    fmi2DoStepTYPE *p_step = load(lib, "fmi2DoStep");
    fmi2TerminateTYPE *p_terminate = load(lib, "fmi2Terminate");

    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    current_call = "fmi2Instantiate";
    instance = p_instantiate("host", fmi2CoSimulation, guid, uri, &callbacks, fmi2False, fmi2True);
    if (!instance) {
        fprintf(stderr, "fmi2_host: fmi2Instantiate returned NULL (model %s, resources %s)\n", id, uri);
        return EXIT_INSTANTIATE;
    }

    current_call = "fmi2SetReal";
    if (n_set) check(p_set(instance, set_vr, n_set, set_val), "fmi2SetReal (--set)");
    current_call = "fmi2SetupExperiment";
    check(p_setup(instance, fmi2False, 0.0, t0, fmi2False, 0.0), "fmi2SetupExperiment");
    current_call = "fmi2EnterInitializationMode";
    check(p_enter(instance), "fmi2EnterInitializationMode");
    current_call = "fmi2ExitInitializationMode";
    check(p_exit(instance), "fmi2ExitInitializationMode");

    double values[MAX_VARS], inputs[MAX_VARS];
    for (long k = 0;; ++k) {
        double t = t0 + (double)k * step;
        current_call = "fmi2GetReal";
        if (n_out) check(p_get(instance, out_vr, n_out, values), "fmi2GetReal");
        printf("%.17g", t);
        for (size_t j = 0; j < n_out; ++j) printf(" %.17g", values[j]);
        printf("\n");
        if (k == n_steps) break;
        for (size_t j = 0; j < n_in; ++j) inputs[j] = in_a[j] + in_b[j] * (double)k;
        current_call = "fmi2SetReal";
        if (n_in) check(p_set(instance, in_vr, n_in, inputs), "fmi2SetReal (--input)");
        current_call = "fmi2DoStep";
        check(p_step(instance, t, step, fmi2True), "fmi2DoStep");
    }
    fflush(stdout);
    if (strcmp(end_at, "none")) {
        current_call = "fmi2Terminate";
        check(p_terminate(instance), "fmi2Terminate");
    }
    if (!strcmp(end_at, "free") || !strcmp(end_at, "dlclose")) {
        current_call = "fmi2FreeInstance";
        p_free(instance);
    }
    if (!strcmp(end_at, "dlclose")) {
        current_call = "dlclose";
        dlclose(lib);
    }
    current_call = "exit";
    return 0;
}
