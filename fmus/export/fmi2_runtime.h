/* fmi2_runtime.h - which Python an FMU runs on in a host that runs none (fmi2_runtime.c).
 *
 * THE ORDER (documented here once; docs/HOSTS.md and `harness doctor` quote it, and `harness doctor`
 * calls this very code through fmi2py_runtime_choice):
 *   1. $STEWART_FMU_PYTHON: a Python executable, or a venv folder (its bin/python3). When set, it is
 *      the only candidate: unusable means fmi2Instantiate returns NULL saying why.
 *   2. the build's interpreter (`executable=` of resources/fmi2_python.cfg), if it still runs;
 *   3. on PATH: python3, then python3.<minor> for every supported minor version, newest first.
 * A candidate is used when it runs (`<python> -I resources/fmi2_probe.py`, no shell), is CPython of a
 * supported version (a bridge binaries/linux64/fmi2_python3<minor>.so is in the FMU) without the
 * free-threaded build, and has a shared libpython. The first such candidate wins; later ones are
 * not looked at. libpython, the standard library and the module search path (a venv's
 * site-packages included) all come from the chosen interpreter.
 */
#ifndef FMI2_RUNTIME_H
#define FMI2_RUNTIME_H

#include <limits.h>
#include <stddef.h>

#define RUNTIME_VARIABLE "STEWART_FMU_PYTHON"
#define RUNTIME_TEXT_MAX 65536

typedef struct {
    int minor;                 /* CPython 3.<minor> */
    char release[32];          /* e.g. 3.12.1 */
    char executable[PATH_MAX]; /* sys.executable of the chosen interpreter */
    char libpython[PATH_MAX];
    char text[RUNTIME_TEXT_MAX]; /* the probe's key=value lines, handed to the bridge */
    char why[2048];              /* which rule chose it, and what was skipped before */
} fmi2_runtime;

/* 1 if binary_dir holds the bridge for CPython 3.<minor>. */
int runtime_supported(const char *binary_dir, int minor);

/* "3.11, 3.12, 3.13": the supported versions (the bridges present), oldest first. */
void runtime_supported_list(const char *binary_dir, char *out, size_t len);

/* Choose the interpreter by THE ORDER above. 0 and `rt` filled, or -1 with a one-line reason. */
int runtime_choose(const char *binary_dir, const char *resources, fmi2_runtime *rt, char *err, size_t errlen);

#endif
