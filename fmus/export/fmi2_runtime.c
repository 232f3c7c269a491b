/* fmi2_runtime.c - choose the Python an FMU runs on in a host that runs none (the order: fmi2_runtime.h).
 *
 * Every candidate is asked by running it once as `<python> -I <resources>/fmi2_probe.py` with
 * posix_spawn: a fixed argv (no shell, so no host string is ever interpreted), stdin and stderr on
 * /dev/null, an empty signal mask, the host's environment (-I makes the interpreter ignore its
 * PYTHON* variables and the user site), a bounded wait. Its answer (fmi2_probe.py) is kept as text
 * and handed to the bridge, which starts the embedded interpreter from it.
 */
#define _GNU_SOURCE
#if defined(__GNUC__) && !defined(__clang__) /* messages are cut at their buffer's size, by design */
#pragma GCC diagnostic ignored "-Wformat-truncation"
#endif
#include "fmi2_runtime.h"

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

extern char **environ;

#define PROBE_NAME "fmi2_probe.py"
#define CONFIG_NAME "fmi2_python.cfg"
#define PROBE_TIMEOUT_MS 60000
#define MAX_MINOR 40

int runtime_supported(const char *binary_dir, int minor) {
    char path[PATH_MAX];
    snprintf(path, sizeof path, "%s/fmi2_python3%d.so", binary_dir, minor);
    return access(path, R_OK) == 0;
}

void runtime_supported_list(const char *binary_dir, char *out, size_t len) {
    size_t n = 0;
    out[0] = '\0';
    for (int minor = 0; minor <= MAX_MINOR && n < len; ++minor)
        if (runtime_supported(binary_dir, minor))
            n += (size_t)snprintf(out + n, len - n, "%s3.%d", n ? ", " : "", minor);
    if (!out[0]) snprintf(out, len, "none (no bridge in %s)", binary_dir);
}

static void append(char *buf, size_t len, const char *fmt, ...) {
    size_t n = strlen(buf);
    if (n + 1 >= len) return;
    va_list args;
    va_start(args, fmt);
    vsnprintf(buf + n, len - n, fmt, args);
    va_end(args);
}

/* An fd >= 3 (so that dup2 onto 0-2 in the child always clears close-on-exec). */
static int high_fd(int fd) {
    if (fd > 2) return fd;
    int moved = fcntl(fd, F_DUPFD_CLOEXEC, 3);
    close(fd);
    return moved;
}

static long elapsed_ms(const struct timespec *since) {
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return (now.tv_sec - since->tv_sec) * 1000L + (now.tv_nsec - since->tv_nsec) / 1000000L;
}

/* Run `exe -I probe` and keep its stdout in rt->text. 0, or -1 with the reason in `why`. */
static int run_probe(const char *exe, const char *probe, fmi2_runtime *rt, char *why, size_t whylen) {
    int fds[2];
    if (pipe2(fds, O_CLOEXEC) != 0) {
        snprintf(why, whylen, "cannot make a pipe: %s", strerror(errno));
        return -1;
    }
    fds[0] = high_fd(fds[0]);
    fds[1] = high_fd(fds[1]);
    if (fds[0] < 0 || fds[1] < 0) {
        snprintf(why, whylen, "cannot make a pipe: %s", strerror(errno));
        if (fds[0] >= 0) close(fds[0]);
        if (fds[1] >= 0) close(fds[1]);
        return -1;
    }
    posix_spawn_file_actions_t actions;
    posix_spawnattr_t attr;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_adddup2(&actions, fds[1], 1);
    posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
    posix_spawnattr_init(&attr);
    sigset_t none, defaults;
    sigemptyset(&none);
    sigemptyset(&defaults);
    sigaddset(&defaults, SIGPIPE);
    sigaddset(&defaults, SIGINT);
    sigaddset(&defaults, SIGTERM);
    posix_spawnattr_setsigmask(&attr, &none);
    posix_spawnattr_setsigdefault(&attr, &defaults);
    posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
    char *argv[] = {(char *)exe, "-I", (char *)probe, NULL};
    pid_t pid;
    int rc = posix_spawn(&pid, exe, &actions, &attr, argv, environ);
    posix_spawn_file_actions_destroy(&actions);
    posix_spawnattr_destroy(&attr);
    close(fds[1]);
    if (rc != 0) {
        close(fds[0]);
        snprintf(why, whylen, "cannot run it: %s", strerror(rc));
        return -1;
    }
    size_t used = 0;
    int overflow = 0, timed_out = 0;
    struct timespec start;
    clock_gettime(CLOCK_MONOTONIC, &start);
    for (;;) {
        long left = PROBE_TIMEOUT_MS - elapsed_ms(&start);
        if (left <= 0) { timed_out = 1; break; }
        struct pollfd p = {fds[0], POLLIN, 0};
        int ready = poll(&p, 1, (int)left);
        if (ready < 0 && errno == EINTR) continue;
        if (ready <= 0) { timed_out = ready == 0; break; }
        char chunk[4096];
        ssize_t got = read(fds[0], chunk, sizeof chunk);
        if (got < 0 && errno == EINTR) continue;
        if (got <= 0) break;
        if (used + (size_t)got + 1 > sizeof rt->text) { overflow = 1; break; }
        memcpy(rt->text + used, chunk, (size_t)got);
        used += (size_t)got;
    }
    rt->text[used] = '\0';
    close(fds[0]);
    if (timed_out || overflow) kill(pid, SIGKILL);
    int status = 0;
    pid_t waited;
    while ((waited = waitpid(pid, &status, 0)) < 0 && errno == EINTR) {
    }
    if (timed_out) {
        snprintf(why, whylen, "did not answer within %d s", PROBE_TIMEOUT_MS / 1000);
        return -1;
    }
    if (overflow) {
        snprintf(why, whylen, "answered more than %zu bytes", sizeof rt->text);
        return -1;
    }
    /* waited < 0: the host reaps children itself (SIGCHLD ignored); the answer's last line tells */
    if (waited == pid && !(WIFEXITED(status) && WEXITSTATUS(status) == 0)) {
        if (WIFEXITED(status)) snprintf(why, whylen, "does not run (exit status %d)", WEXITSTATUS(status));
        else snprintf(why, whylen, "does not run (signal %d)", WTERMSIG(status));
        return -1;
    }
    if (used < 6 || strcmp(rt->text + used - 6, "end=1\n") != 0) {
        snprintf(why, whylen, "gave no answer to %s", PROBE_NAME);
        return -1;
    }
    return 0;
}

/* The value of `key=` in key=value lines (the first one), or "" when absent. */
static void text_value(const char *text, const char *key, char *out, size_t len) {
    size_t klen = strlen(key);
    out[0] = '\0';
    for (const char *line = text; line && *line;) {
        const char *end = strchr(line, '\n');
        size_t n = end ? (size_t)(end - line) : strlen(line);
        if (n > klen && strncmp(line, key, klen) == 0 && line[klen] == '=') {
            snprintf(out, len, "%.*s", (int)(n - klen - 1), line + klen + 1);
            return;
        }
        line = end ? end + 1 : NULL;
    }
}

/* Probe `exe` and check it is usable: 0, or -1 with the reason in `why`. */
static int try_candidate(const char *binary_dir, const char *resources, const char *exe, fmi2_runtime *rt,
                         char *why, size_t whylen) {
    struct stat st;
    if (stat(exe, &st) != 0) {
        snprintf(why, whylen, "%s: %s", exe, strerror(errno));
        return -1;
    }
    if (!S_ISREG(st.st_mode) || access(exe, X_OK) != 0) {
        snprintf(why, whylen, "%s: not an executable file", exe);
        return -1;
    }
    char probe[PATH_MAX], reason[1024];
    snprintf(probe, sizeof probe, "%s/%s", resources, PROBE_NAME);
    if (run_probe(exe, probe, rt, reason, sizeof reason) != 0) {
        snprintf(why, whylen, "%s %s", exe, reason);
        return -1;
    }
    char impl[64], version[32], threaded[8], supported[256];
    text_value(rt->text, "implementation", impl, sizeof impl);
    text_value(rt->text, "version", version, sizeof version);
    text_value(rt->text, "release", rt->release, sizeof rt->release);
    text_value(rt->text, "free_threaded", threaded, sizeof threaded);
    text_value(rt->text, "executable", rt->executable, sizeof rt->executable);
    text_value(rt->text, "libpython", rt->libpython, sizeof rt->libpython);
    runtime_supported_list(binary_dir, supported, sizeof supported);
    int major = 0, minor = -1;
    if (sscanf(version, "%d.%d", &major, &minor) != 2) major = 0;
    if (strcmp(impl, "cpython") != 0) {
        snprintf(why, whylen, "%s is %s, not CPython (supported: CPython %s)", exe, impl[0] ? impl : "unknown",
                 supported);
        return -1;
    }
    if (major != 3 || !runtime_supported(binary_dir, minor)) {
        snprintf(why, whylen, "%s is Python %s: this FMU supports CPython %s", exe, rt->release, supported);
        return -1;
    }
    if (strcmp(threaded, "0") != 0) {
        snprintf(why, whylen, "%s is a free-threaded build (not supported)", exe);
        return -1;
    }
    if (!rt->libpython[0]) {
        snprintf(why, whylen, "%s (Python %s) has no shared libpython (a build with --enable-shared is needed)",
                 exe, rt->release);
        return -1;
    }
    rt->minor = minor;
    return 0;
}

/* The first executable `name` in a folder of $PATH (empty entries skipped), or -1. */
static int on_path(const char *name, char *out, size_t len) {
    const char *path = getenv("PATH");
    if (!path || !*path) path = "/usr/bin:/bin";
    for (const char *dir = path; *dir;) {
        const char *colon = strchr(dir, ':');
        size_t n = colon ? (size_t)(colon - dir) : strlen(dir);
        if (n) {
            struct stat st;
            snprintf(out, len, "%.*s/%s", (int)n, dir, name);
            if (stat(out, &st) == 0 && S_ISREG(st.st_mode) && access(out, X_OK) == 0) return 0;
        }
        if (!colon) break;
        dir = colon + 1;
    }
    return -1;
}

/* `STEWART_FMU_PYTHON`: an executable, or a venv (or any prefix) folder: its bin/python3. */
static void named_executable(const char *value, char *out, size_t len) {
    struct stat st;
    if (stat(value, &st) == 0 && S_ISDIR(st.st_mode)) {
        snprintf(out, len, "%s/bin/python3", value);
        if (access(out, X_OK) != 0) snprintf(out, len, "%s/bin/python", value);
    } else {
        snprintf(out, len, "%s", value);
    }
}

int runtime_choose(const char *binary_dir, const char *resources, fmi2_runtime *rt, char *err, size_t errlen) {
    char exe[PATH_MAX], why[1024], skipped[2048] = "";
    const char *named = getenv(RUNTIME_VARIABLE);
    if (named && *named) { /* 1: the variable, the only candidate when set */
        named_executable(named, exe, sizeof exe);
        if (try_candidate(binary_dir, resources, exe, rt, why, sizeof why) != 0) {
            snprintf(err, errlen, "%s=%s is not usable: %s", RUNTIME_VARIABLE, named, why);
            return -1;
        }
        snprintf(rt->why, sizeof rt->why, "%s names it", RUNTIME_VARIABLE);
        return 0;
    }
    append(skipped, sizeof skipped, "%s unset", RUNTIME_VARIABLE);
    char cfg[PATH_MAX], line[PATH_MAX + 64];
    snprintf(cfg, sizeof cfg, "%s/%s", resources, CONFIG_NAME);
    FILE *f = fopen(cfg, "r");
    exe[0] = '\0';
    while (f && fgets(line, sizeof line, f)) {
        line[strcspn(line, "\r\n")] = '\0';
        if (strncmp(line, "executable=", 11) == 0) snprintf(exe, sizeof exe, "%s", line + 11);
    }
    if (f) fclose(f);
    if (exe[0]) { /* 2: the build's interpreter */
        if (try_candidate(binary_dir, resources, exe, rt, why, sizeof why) == 0) {
            snprintf(rt->why, sizeof rt->why, "the interpreter the FMU was built with (%s unset)", RUNTIME_VARIABLE);
            return 0;
        }
        append(skipped, sizeof skipped, "; the build's interpreter %s", why);
    }
    char names[MAX_MINOR + 2][16];
    int n_names = 0;
    snprintf(names[n_names++], sizeof names[0], "python3");
    for (int minor = MAX_MINOR; minor >= 0; --minor)
        if (runtime_supported(binary_dir, minor)) snprintf(names[n_names++], sizeof names[0], "python3.%d", minor);
    for (int i = 0; i < n_names; ++i) { /* 3: PATH */
        if (on_path(names[i], exe, sizeof exe) != 0) {
            append(skipped, sizeof skipped, "; no %s on PATH", names[i]);
            continue;
        }
        if (try_candidate(binary_dir, resources, exe, rt, why, sizeof why) == 0) {
            snprintf(rt->why, sizeof rt->why, "the first %s on PATH (%s)", names[i], skipped);
            return 0;
        }
        append(skipped, sizeof skipped, "; %s on PATH: %s", names[i], why);
    }
    char supported[256];
    runtime_supported_list(binary_dir, supported, sizeof supported);
    snprintf(err, errlen, "no usable Python found (%s): install CPython %s with a shared libpython, or set %s "
             "to a Python executable or venv", skipped, supported, RUNTIME_VARIABLE);
    return -1;
}
