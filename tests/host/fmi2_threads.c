/*
 * fmi2_threads: instantiate several FMUs at the same moment, one thread each (FMI 2.0 calls only).
 *
 * Usage: fmi2_threads <unzipped_fmu_dir> <model_identifier> <guid> [<dir> <id> <guid> ...]
 *
 * Every thread dlopens its FMU's binary (RTLD_LOCAL), waits at a barrier, then calls
 * fmi2Instantiate; the main thread frees the instances and returns. Exit codes: 0 every instance
 * created, 2 usage, 3 dlopen/dlsym failed, 5 an fmi2Instantiate returned NULL.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#include "fmi2Functions.h"

#define MAX_FMUS 8

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env;
    va_list args;
    va_start(args, message);
    fprintf(stderr, "[%d] %s %s: ", (int)status, name ? name : "?", category ? category : "");
    vfprintf(stderr, message, args);
    fputc('\n', stderr);
    va_end(args);
}

static fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
static pthread_barrier_t barrier;

struct job {
    const char *dir, *id, *guid;
    void *lib;
    fmi2Component instance;
    int failed;
};

static void *instantiate(void *arg) {
    struct job *job = arg;
    char path[4096], uri[4200];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", job->dir, job->id);
    snprintf(uri, sizeof uri, "file://%s/resources", job->dir);
    job->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    fmi2InstantiateTYPE *create = job->lib ? (fmi2InstantiateTYPE *)dlsym(job->lib, "fmi2Instantiate") : NULL;
    if (!create) fprintf(stderr, "fmi2_threads: %s: %s\n", path, dlerror());
    pthread_barrier_wait(&barrier);
    if (!create) {
        job->failed = 3;
        return NULL;
    }
    job->instance = create(job->id, fmi2CoSimulation, job->guid, uri, &callbacks, fmi2False, fmi2False);
    if (!job->instance) {
        fprintf(stderr, "fmi2_threads: fmi2Instantiate returned NULL for %s\n", job->id);
        job->failed = 5;
    }
    return NULL;
}

int main(int argc, char **argv) {
    int n = (argc - 1) / 3;
    if (argc < 4 || (argc - 1) % 3 || n > MAX_FMUS) {
        fprintf(stderr, "usage: fmi2_threads <dir> <model_identifier> <guid> [...] (at most %d)\n", MAX_FMUS);
        return 2;
    }
    pthread_t threads[MAX_FMUS];
    struct job jobs[MAX_FMUS] = {0};
    pthread_barrier_init(&barrier, NULL, (unsigned)n);
    for (int i = 0; i < n; ++i) {
        jobs[i].dir = argv[1 + 3 * i];
        jobs[i].id = argv[2 + 3 * i];
        jobs[i].guid = argv[3 + 3 * i];
        pthread_create(&threads[i], NULL, instantiate, &jobs[i]);
    }
    int code = 0;
    for (int i = 0; i < n; ++i) {
        pthread_join(threads[i], NULL);
        if (jobs[i].failed > code) code = jobs[i].failed;
    }
    int created = 0;
    for (int i = 0; i < n; ++i) {
        if (!jobs[i].instance) continue;
        ++created;
        fmi2FreeInstanceTYPE *free_instance = (fmi2FreeInstanceTYPE *)dlsym(jobs[i].lib, "fmi2FreeInstance");
        if (free_instance) free_instance(jobs[i].instance);
    }
    printf("%d of %d instantiated\n", created, n);
    return code;
}
