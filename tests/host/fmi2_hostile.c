/*
 * fmi2_hostile: an FMI 2.0 host that calls an FMU's functions in any order with any arguments, to
 * prove that every refusal is an FMI status with a log line, never a crash or a hang.
 *
 * Usage:
 *   fmi2_hostile <unzipped_fmu_dir> <model_identifier> <guid> script <op> ...
 *   fmi2_hostile <unzipped_fmu_dir> <model_identifier> <guid> fuzz <n_vars> <seed> <n_sequences>
 *                <n_calls> <seconds> [<canary_state_file>]
 *
 * script: the ops one after the other on one instance slot; each prints one line to stdout,
 *   "<op> <status>" (and the values of a get, "%.17g"). Ops (t may be "now": the host's time, the
 *   start time plus the steps that returned OK):
 *     inst | inst-null-name | inst-null-guid | inst-wrong-guid | inst-null-uri | inst-bogus-uri | inst-me
 *     inst-loop:N (N instances created and freed)     free | free-null
 *     setup:start[:stop]   enter   exit   terminate   reset   step:t:h
 *     getR:vr,vr..   setR:vr=x,vr=x..   getI / setI / getB / setB (same syntax)   getR-null
 *     getstate   setstate   freestate   serialize:FILE   deserialize:FILE (then fmi2SetFMUstate)
 * fuzz: n_sequences seeded random sequences of n_calls calls each (seed, seed+1, ...), each in a
 *   child process killed after `seconds`: the functions in random orders, random value references
 *   (0 .. n_vars+3, and huge ones), sizes (0, up to n_vars+2, huge), NaN/inf/huge values, NULL
 *   arrays, states got, set, freed, serialized, and random or damaged bytes deserialized (the
 *   canary file's among them). Prints one line per sequence and a summary:
 *     "fuzz: <n> sequences, <ok> clean, <signals> signals, <hangs> hangs, <unlogged> unlogged refusals"
 *   and exits 0 only when every sequence was clean.
 * Logger lines go to stderr: "[<status>] <instance> <category>: <message>". A call that returns
 * fmi2Error without a logger line of status fmi2Error is an unlogged refusal (exit code 9).
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "fmi2Functions.h"

#define BUF 4096      /* every array passed is this long: an nvr beyond it is only ever refused */
#define MAX_STATES 4

static struct {
#define FN(name) fmi2##name##TYPE *name;
    FN(Instantiate) FN(FreeInstance) FN(SetupExperiment) FN(EnterInitializationMode) FN(ExitInitializationMode)
    FN(Terminate) FN(Reset) FN(DoStep) FN(GetReal) FN(SetReal) FN(GetInteger) FN(SetInteger) FN(GetBoolean)
    FN(SetBoolean) FN(GetString) FN(SetString) FN(GetFMUstate) FN(SetFMUstate) FN(FreeFMUstate)
    FN(SerializedFMUstateSize) FN(SerializeFMUstate) FN(DeSerializeFMUstate) FN(SetDebugLogging)
    FN(GetRealStatus) FN(GetBooleanStatus) FN(GetStatus) FN(CancelStep) FN(GetDirectionalDerivative)
#undef FN
} fmi;

static const char *dir, *identifier, *guid;
static char uri[8192];
static int errors_logged; /* logger calls with status >= fmi2Error since the last reset */
static int quiet;         /* fuzz: the FMU's log lines are counted, not printed */

static const char *status_name(fmi2Status s) {
    switch (s) {
    case fmi2OK: return "fmi2OK";
    case fmi2Warning: return "fmi2Warning";
    case fmi2Discard: return "fmi2Discard";
    case fmi2Error: return "fmi2Error";
    case fmi2Fatal: return "fmi2Fatal";
    case fmi2Pending: return "fmi2Pending";
    }
    return "illegal-status";
}

static void logger_impl(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status, fmi2String category,
                        fmi2String message, ...) {
    (void)env;
    if (status >= fmi2Error) ++errors_logged;
    if (quiet) return;
    va_list args;
    va_start(args, message);
    fprintf(stderr, "[%s] %s %s: ", status_name(status), instance ? instance : "?", category ? category : "");
    vfprintf(stderr, message ? message : "", args);
    fputc('\n', stderr);
    va_end(args);
}

static const fmi2CallbackFunctions callbacks = {logger_impl, calloc, free, NULL, NULL};

static void *load(void *lib, const char *name) {
    void *sym = dlsym(lib, name);
    if (!sym) {
        fprintf(stderr, "fmi2_hostile: dlsym(%s) failed: %s\n", name, dlerror());
        exit(4);
    }
    return sym;
}

static void load_fmu(void) {
    char path[8192];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, identifier);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "fmi2_hostile: dlopen failed: %s\n", dlerror());
        exit(3);
    }
#define LOAD(name) fmi.name = (fmi2##name##TYPE *)load(lib, "fmi2" #name);
    LOAD(Instantiate) LOAD(FreeInstance) LOAD(SetupExperiment) LOAD(EnterInitializationMode)
    LOAD(ExitInitializationMode) LOAD(Terminate) LOAD(Reset) LOAD(DoStep) LOAD(GetReal) LOAD(SetReal)
    LOAD(GetInteger) LOAD(SetInteger) LOAD(GetBoolean) LOAD(SetBoolean) LOAD(GetString) LOAD(SetString)
    LOAD(GetFMUstate) LOAD(SetFMUstate) LOAD(FreeFMUstate) LOAD(SerializedFMUstateSize) LOAD(SerializeFMUstate)
    LOAD(DeSerializeFMUstate) LOAD(SetDebugLogging) LOAD(GetRealStatus) LOAD(GetBooleanStatus) LOAD(GetStatus)
    LOAD(CancelStep) LOAD(GetDirectionalDerivative)
#undef LOAD
    snprintf(uri, sizeof uri, "file://%s/resources", dir);
}

/* ------------------------------------------------------------------------------------ the calls */
static fmi2Component c;
static fmi2FMUstate states[MAX_STATES];
static double host_time, start_time;
static int unlogged;
static const char *op_name;

/* Count a call: an fmi2Error with no error logged during it is an unlogged refusal (a call on no
 * instance has nobody to log through, and is not counted). */
static fmi2Status counted(fmi2Status s, int before, int has_instance) {
    if (s == fmi2Error && has_instance && errors_logged == before) {
        ++unlogged;
        fprintf(stderr, "fmi2_hostile: UNLOGGED fmi2Error from %s\n", op_name);
    }
    return s;
}

static fmi2Component instantiate(const char *name, fmi2Type type, const char *g, const char *u) {
    return fmi.Instantiate(name, type, g, u, &callbacks, fmi2False, fmi2False);
}

static void drop_instance(void) {
    if (c) fmi.FreeInstance(c);
    c = NULL;
    memset(states, 0, sizeof states); /* freed with the instance */
}

static char *read_file(const char *path, size_t *size) {
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *data = malloc(n > 0 ? (size_t)n : 1);
    *size = data && n >= 0 ? fread(data, 1, (size_t)n, f) : 0;
    fclose(f);
    return data;
}

static double time_arg(const char *s) { return strcmp(s, "now") == 0 ? host_time : strtod(s, NULL); }

static size_t parse_vrs(const char *list, fmi2ValueReference *vr, double *values) {
    size_t n = 0;
    char buf[8192];
    snprintf(buf, sizeof buf, "%s", list);
    for (char *tok = strtok(buf, ","); tok && n < BUF; tok = strtok(NULL, ",")) {
        char *eq = strchr(tok, '=');
        vr[n] = (fmi2ValueReference)strtoul(tok, NULL, 10);
        values[n++] = eq ? strtod(eq + 1, NULL) : 0.0;
    }
    return n;
}

static void print_status(const char *op, fmi2Status s) { printf("%s %s\n", op, status_name(s)); }

static fmi2Status checked(const char *op, fmi2Status s, int before) {
    op_name = op;
    return counted(s, before, c != NULL);
}

static void run_op(const char *op) {
    static fmi2ValueReference vr[BUF];
    static double rv[BUF];
    static fmi2Integer iv[BUF];
    static fmi2Boolean bv[BUF];
    int before = errors_logged;
    fmi2Status s = fmi2OK;
    if (!strcmp(op, "inst") || !strcmp(op, "inst-null-name") || !strcmp(op, "inst-null-guid")
        || !strcmp(op, "inst-wrong-guid") || !strcmp(op, "inst-null-uri") || !strcmp(op, "inst-bogus-uri")
        || !strcmp(op, "inst-me")) {
        drop_instance();
        const char *name = strcmp(op, "inst-null-name") ? "hostile" : NULL;
        const char *g = !strcmp(op, "inst-null-guid") ? NULL : !strcmp(op, "inst-wrong-guid") ? "{not-it}" : guid;
        const char *u = !strcmp(op, "inst-null-uri") ? NULL : !strcmp(op, "inst-bogus-uri") ? "http://x/%zz" : uri;
        c = instantiate(name, strcmp(op, "inst-me") ? fmi2CoSimulation : fmi2ModelExchange, g, u);
        host_time = start_time = 0.0;
        printf("%s %s logged=%d\n", op, c ? "instance" : "NULL", errors_logged - before);
        return;
    }
    if (!strncmp(op, "inst-loop:", 10)) {
        drop_instance();
        long n = strtol(op + 10, NULL, 10), made = 0;
        for (long i = 0; i < n; ++i) {
            fmi2Component k = instantiate("loop", fmi2CoSimulation, guid, uri);
            if (k) ++made;
            if (k) fmi.FreeInstance(k);
        }
        printf("%s %ld\n", op, made);
        return;
    }
    if (!strcmp(op, "free")) { drop_instance(); printf("free done\n"); return; }
    if (!strcmp(op, "free-null")) { fmi.FreeInstance(NULL); printf("free-null done\n"); return; }
    if (!strncmp(op, "setup:", 6)) {
        char buf[256];
        snprintf(buf, sizeof buf, "%s", op + 6);
        char *stop = strchr(buf, ':');
        if (stop) *stop++ = '\0';
        start_time = host_time = strtod(buf, NULL);
        s = fmi.SetupExperiment(c, fmi2False, 0.0, start_time, stop != NULL, stop ? strtod(stop, NULL) : 0.0);
    } else if (!strcmp(op, "enter")) {
        s = fmi.EnterInitializationMode(c);
    } else if (!strcmp(op, "exit")) {
        s = fmi.ExitInitializationMode(c);
    } else if (!strcmp(op, "terminate")) {
        s = fmi.Terminate(c);
    } else if (!strcmp(op, "reset")) {
        s = fmi.Reset(c);
        host_time = 0.0;
    } else if (!strncmp(op, "step:", 5)) {
        char buf[256];
        snprintf(buf, sizeof buf, "%s", op + 5);
        char *h = strchr(buf, ':');
        if (!h) { printf("%s usage\n", op); return; }
        *h++ = '\0';
        double t = time_arg(buf), dt = strtod(h, NULL);
        s = fmi.DoStep(c, t, dt, fmi2True);
        if (s == fmi2OK || s == fmi2Warning) host_time = t + dt;
    } else if (!strcmp(op, "getR-null")) {
        s = fmi.GetReal(c, NULL, 1, NULL);
    } else if (!strncmp(op, "getR:", 5) || !strncmp(op, "getI:", 5) || !strncmp(op, "getB:", 5)) {
        size_t n = parse_vrs(op + 5, vr, rv);
        s = op[3] == 'R' ? fmi.GetReal(c, vr, n, rv) : op[3] == 'I' ? fmi.GetInteger(c, vr, n, iv)
                                                                    : fmi.GetBoolean(c, vr, n, bv);
        printf("%s %s", op, status_name(checked(op, s, before)));
        for (size_t i = 0; s <= fmi2Warning && i < n; ++i)
            printf(" %.17g", op[3] == 'R' ? rv[i] : op[3] == 'I' ? (double)iv[i] : (double)bv[i]);
        printf("\n");
        return;
    } else if (!strncmp(op, "setR:", 5) || !strncmp(op, "setI:", 5) || !strncmp(op, "setB:", 5)) {
        size_t n = parse_vrs(op + 5, vr, rv);
        for (size_t i = 0; i < n; ++i) { iv[i] = (fmi2Integer)rv[i]; bv[i] = rv[i] != 0.0; }
        s = op[3] == 'R' ? fmi.SetReal(c, vr, n, rv) : op[3] == 'I' ? fmi.SetInteger(c, vr, n, iv)
                                                                    : fmi.SetBoolean(c, vr, n, bv);
    } else if (!strcmp(op, "getstate")) {
        s = fmi.GetFMUstate(c, &states[0]);
    } else if (!strcmp(op, "setstate")) {
        s = fmi.SetFMUstate(c, states[0]);
    } else if (!strcmp(op, "freestate")) {
        s = fmi.FreeFMUstate(c, &states[0]);
    } else if (!strncmp(op, "serialize:", 10)) {
        size_t size = 0;
        s = fmi.SerializedFMUstateSize(c, states[0], &size);
        char *data = s == fmi2OK ? malloc(size ? size : 1) : NULL;
        if (data) s = fmi.SerializeFMUstate(c, states[0], data, size);
        FILE *f = data && s == fmi2OK ? fopen(op + 10, "wb") : NULL;
        if (f) { fwrite(data, 1, size, f); fclose(f); }
        free(data);
    } else if (!strncmp(op, "deserialize:", 12)) {
        size_t size = 0;
        char *data = read_file(op + 12, &size);
        if (!data) { printf("%s unreadable\n", op); return; }
        fmi2FMUstate made = NULL;
        s = fmi.DeSerializeFMUstate(c, data, size, &made);
        free(data);
        printf("%s %s\n", op, status_name(checked(op, s, before)));
        if (s == fmi2OK) {
            before = errors_logged;
            s = fmi.SetFMUstate(c, made);
            printf("setstate %s\n", status_name(checked("setstate", s, before)));
            fmi.FreeFMUstate(c, &made);
        }
        return;
    } else {
        printf("%s unknown-op\n", op);
        return;
    }
    print_status(op, checked(op, s, before));
}

/* ------------------------------------------------------------------------------------ fuzzing */
static uint64_t rng;
static uint64_t next(void) { /* splitmix64 */
    uint64_t z = (rng += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}
static unsigned below(unsigned n) { return (unsigned)(next() % n); }

static double any_double(void) {
    static const double special[] = {0.0, -0.0, 1.0, -1.0, 1e-3, 0.5, 2.0, 1e308, -1e308, 5e-324, 1e20, -1e20};
    switch (below(6)) {
    case 0: return NAN;
    case 1: return below(2) ? INFINITY : -INFINITY;
    case 2: return special[below(sizeof special / sizeof *special)];
    default: return ((double)(next() >> 11) / 9007199254740992.0 - 0.5) * pow(10.0, (double)below(12) - 4.0);
    }
}

static size_t any_nvr(unsigned n_vars) {
    switch (below(10)) {
    case 0: return 0;
    case 1: return (size_t)1 << (20 + below(40)); /* huge: refused, never read */
    case 2: return SIZE_MAX;
    default: return 1 + below(n_vars + 2 < BUF ? n_vars + 2 : BUF);
    }
}

static fmi2ValueReference any_vr(unsigned n_vars) {
    switch (below(12)) {
    case 0: return 0xFFFFFFFFu;
    case 1: return n_vars + below(4);
    default: return below(n_vars ? n_vars : 1);
    }
}

static void fuzz_sequence(unsigned n_vars, unsigned n_calls, const char *canary) {
    static fmi2ValueReference vr[BUF];
    static double rv[BUF];
    static fmi2Integer iv[BUF];
    static fmi2Boolean bv[BUF];
    static fmi2String sv[BUF];
    static char bytes[1 << 16];
    size_t serialized_size = 0;
    c = instantiate("fuzz", fmi2CoSimulation, guid, uri);
    double t = 0.0, h = 1e-3;
    for (unsigned k = 0; k < n_calls; ++k) {
        int before = errors_logged;
        fmi2Status s = fmi2OK;
        const char *name = "?";
        unsigned pick = below(30);
        if (!c && pick > 2) pick = 0;
        size_t nvr = any_nvr(n_vars);
        size_t fill = nvr < BUF ? nvr : BUF;
        for (size_t i = 0; i < fill; ++i) {
            vr[i] = below(3) ? below(n_vars ? n_vars : 1) : any_vr(n_vars);
            rv[i] = any_double();
            iv[i] = below(3) ? (fmi2Integer)below(4) : (fmi2Integer)next();
            bv[i] = below(3) ? (fmi2Boolean)below(2) : (fmi2Boolean)next();
            sv[i] = below(8) ? "text" : NULL;
        }
        const fmi2ValueReference *vp = below(12) ? vr : NULL;
        int null_values = below(12) == 0;
        fmi2FMUstate *slot = &states[below(MAX_STATES)];
        switch (pick) {
        case 0:
            name = "fmi2Instantiate";
            drop_instance();
            c = instantiate(below(10) ? "fuzz" : NULL, below(10) ? fmi2CoSimulation : fmi2ModelExchange,
                            below(10) ? guid : below(2) ? NULL : "{wrong}", below(10) ? uri : "file:///nonexistent");
            t = 0.0;
            continue;
        case 1: name = "fmi2FreeInstance"; drop_instance(); continue;
        case 2: name = "fmi2Reset"; s = c ? fmi.Reset(c) : fmi2OK; t = 0.0; break;
        case 3:
            name = "fmi2SetupExperiment";
            t = below(4) ? 0.0 : any_double();
            s = fmi.SetupExperiment(c, (fmi2Boolean)below(2), any_double(), t, (fmi2Boolean)below(2),
                                    below(2) ? t + 1.0 : any_double());
            break;
        case 4: case 5: name = "fmi2EnterInitializationMode"; s = fmi.EnterInitializationMode(c); break;
        case 6: case 7: name = "fmi2ExitInitializationMode"; s = fmi.ExitInitializationMode(c); break;
        case 8: case 9: case 10: case 11: {
            name = "fmi2DoStep";
            double tt = below(5) ? t : any_double(), hh = below(5) ? h : any_double();
            s = fmi.DoStep(c, tt, hh, (fmi2Boolean)below(2));
            if (s <= fmi2Warning) t = tt + hh;
            break;
        }
        case 12: name = "fmi2Terminate"; s = fmi.Terminate(c); break;
        case 13: case 14: name = "fmi2GetReal"; s = fmi.GetReal(c, vp, nvr, null_values ? NULL : rv); break;
        case 15: case 16: name = "fmi2SetReal"; s = fmi.SetReal(c, vp, nvr, null_values ? NULL : rv); break;
        case 17: name = "fmi2GetInteger"; s = fmi.GetInteger(c, vp, nvr, null_values ? NULL : iv); break;
        case 18: name = "fmi2SetInteger"; s = fmi.SetInteger(c, vp, nvr, null_values ? NULL : iv); break;
        case 19: name = "fmi2GetBoolean"; s = fmi.GetBoolean(c, vp, nvr, null_values ? NULL : bv); break;
        case 20: name = "fmi2SetBoolean"; s = fmi.SetBoolean(c, vp, nvr, null_values ? NULL : bv); break;
        case 21:
            name = below(2) ? "fmi2GetString" : "fmi2SetString";
            s = name[4] == 'G' ? fmi.GetString(c, vp, nvr, null_values ? NULL : sv)
                               : fmi.SetString(c, vp, nvr, null_values ? NULL : sv);
            break;
        case 22: name = "fmi2GetFMUstate"; s = fmi.GetFMUstate(c, below(15) ? slot : NULL); break;
        case 23: name = "fmi2SetFMUstate"; s = fmi.SetFMUstate(c, *slot); if (s <= fmi2Warning) t = NAN; break;
        case 24: name = "fmi2FreeFMUstate"; s = fmi.FreeFMUstate(c, below(15) ? slot : NULL); break;
        case 25: {
            name = "fmi2SerializeFMUstate";
            size_t size = 0;
            s = fmi.SerializedFMUstateSize(c, *slot, below(15) ? &size : NULL);
            if (s == fmi2OK && size <= sizeof bytes) {
                before = errors_logged;
                size_t given = below(6) ? size : size / 2;
                s = fmi.SerializeFMUstate(c, *slot, below(15) ? bytes : NULL, given);
                if (s == fmi2OK) serialized_size = size;
            }
            break;
        }
        case 26: case 27: {
            name = "fmi2DeSerializeFMUstate";
            size_t size = serialized_size;
            unsigned how = below(5);
            if (how == 0 || !size) { /* random bytes */
                size = below(512);
                for (size_t i = 0; i < size; ++i) bytes[i] = (char)next();
            } else if (how == 1) {   /* one byte changed */
                bytes[below((unsigned)size)] ^= (char)(1u << below(8));
            } else if (how == 2) {   /* truncated */
                size = below((unsigned)size);
            } else if (how == 3 && canary) { /* the hostile file */
                FILE *f = fopen(canary, "rb");
                size = f ? fread(bytes, 1, sizeof bytes, f) : 0;
                if (f) fclose(f);
            }
            fmi2FMUstate made = NULL;
            s = fmi.DeSerializeFMUstate(c, below(15) ? bytes : NULL, size, below(15) ? &made : NULL);
            if (made && !*slot && below(2)) *slot = made; /* kept for later calls */
            else if (made) fmi.FreeFMUstate(c, &made);
            break;
        }
        case 28: {
            name = "fmi2SetDebugLogging";
            fmi2String cats[2] = {"logStatusError", below(2) ? "logAll" : NULL};
            s = fmi.SetDebugLogging(c, (fmi2Boolean)below(2), below(3), below(10) ? cats : NULL);
            break;
        }
        default: {
            name = "fmi2GetRealStatus";
            fmi2Real value;
            fmi2Boolean flag;
            s = below(2) ? fmi.GetRealStatus(c, (fmi2StatusKind)below(5), below(10) ? &value : NULL)
                         : fmi.GetBooleanStatus(c, (fmi2StatusKind)below(5), below(10) ? &flag : NULL);
            break;
        }
        }
        op_name = name;
        counted(s, before, c != NULL);
        if (isnan(t)) t = 0.0; /* after a state restore the host no longer knows the time: often refused */
    }
    drop_instance();
}

static int fuzz(int argc, char **argv) {
    if (argc < 10) return 2;
    unsigned n_vars = (unsigned)strtoul(argv[5], NULL, 10);
    uint64_t seed = strtoull(argv[6], NULL, 10);
    unsigned n_seq = (unsigned)strtoul(argv[7], NULL, 10), n_calls = (unsigned)strtoul(argv[8], NULL, 10);
    unsigned seconds = (unsigned)strtoul(argv[9], NULL, 10);
    const char *canary = argc > 10 ? argv[10] : NULL;
    unsigned clean = 0, signals = 0, hangs = 0, unlogged_seqs = 0;
    /* the interpreter, the FMU's code and its compiled kernels loaded once, here (one legal step):
     * each child starts from this process */
    load_fmu();
    quiet = 1;
    fmi2Component warm = instantiate("warm-up", fmi2CoSimulation, guid, uri);
    if (!warm) {
        fprintf(stderr, "fmi2_hostile: fmi2Instantiate returned NULL\n");
        return 5;
    }
    fmi.SetupExperiment(warm, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    fmi.EnterInitializationMode(warm);
    fmi.ExitInitializationMode(warm);
    fmi.DoStep(warm, 0.0, 1e-3, fmi2True);
    fmi.FreeInstance(warm);
    for (unsigned q = 0; q < n_seq; ++q) {
        fflush(stdout);
        pid_t pid = fork();
        if (pid == 0) {
            alarm(seconds);
            rng = seed + q;
            fuzz_sequence(n_vars, n_calls, canary);
            fflush(stdout);
            _exit(unlogged ? 9 : 0);
        }
        int status = 0;
        waitpid(pid, &status, 0);
        const char *verdict = "clean";
        if (WIFSIGNALED(status) && WTERMSIG(status) == SIGALRM) { ++hangs; verdict = "hang"; }
        else if (WIFSIGNALED(status)) { ++signals; verdict = strsignal(WTERMSIG(status)); }
        else if (WEXITSTATUS(status) == 9) { ++unlogged_seqs; verdict = "unlogged"; }
        else if (WEXITSTATUS(status) != 0) { ++signals; verdict = "exit"; }
        else ++clean;
        printf("seed %llu: %s\n", (unsigned long long)(seed + q), verdict);
    }
    printf("fuzz: %u sequences, %u clean, %u signals, %u hangs, %u unlogged refusals\n", n_seq, clean, signals,
           hangs, unlogged_seqs);
    return clean == n_seq ? 0 : 1;
}

int main(int argc, char **argv) {
    if (argc < 5) {
        fprintf(stderr, "usage: fmi2_hostile <dir> <model_identifier> <guid> script <op> ... | "
                        "fuzz <n_vars> <seed> <n_sequences> <n_calls> <seconds> [<canary_state_file>]\n");
        return 2;
    }
    dir = argv[1];
    identifier = argv[2];
    guid = argv[3];
    setvbuf(stdout, NULL, _IOLBF, 0);
    if (!strcmp(argv[4], "fuzz")) return fuzz(argc, argv);
    if (strcmp(argv[4], "script")) return 2;
    load_fmu();
    for (int i = 5; i < argc; ++i) run_op(argv[i]);
    drop_instance();
    return unlogged ? 9 : 0;
}
