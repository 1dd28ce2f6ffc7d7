/* A minimal non-Python FMI 2.0 importer: what a C/C++ tool does with one of our FMUs.
 *
 *   host UNZIPPED_FMU_DIR MODEL_IDENTIFIER [T] [--dlclose | --quick-exit]
 *
 * dlopens binaries/linux64/<id>.so with RTLD_NOW (so a missing libpython is reported by dlopen
 * instead of killing the process at the first call), instantiates it as co-simulation, sets the
 * parameter T (vr 0) and the input u = 1 (vr 3) of a `lag`, steps 100 x 0.01 s and prints y (vr 4).
 * Every FMU log message is printed as "log <status> <category>: <message>". Exit codes: 0 ok,
 * 2 usage, 3 dlopen failed, 4 instantiate failed, 5 an FMI call failed. --dlclose unloads the
 * library at the end (some hosts do, some never do); --quick-exit ends with _exit(0) after the
 * instance is freed, skipping the exit handlers and static destructors of the loaded libraries.
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    char buf[4096];
    va_list ap;
    va_start(ap, message);
    vsnprintf(buf, sizeof buf, message, ap);
    va_end(ap);
    printf("log %d %s: %s\n", (int)status, category ? category : "", buf);
    fflush(stdout);
}

#define LOAD(name)                                                              \
    name##TYPE *name = (name##TYPE *)dlsym(lib, #name);                          \
    if (!name) { printf("missing symbol %s\n", #name); return 3; }

static int quick = 0; /* --quick-exit */

static int finish(int code) {
    fflush(stdout);
    if (quick) _exit(code);
    return code;
}

#define CALL(expr)                                                              \
    if ((st = (expr)) > fmi2Warning) { printf("failed: %s -> status %d\n", #expr, st); return finish(5); }

int main(int argc, char **argv) {
    if (argc < 3) { fprintf(stderr, "usage: host DIR ID [T] [--dlclose]\n"); return 2; }
    const char *dir = argv[1], *id = argv[2];
    double T = argc > 3 && strncmp(argv[3], "--", 2) ? atof(argv[3]) : 0.5;
    int do_close = argc > 3 && !strcmp(argv[argc - 1], "--dlclose");
    quick = argc > 3 && !strcmp(argv[argc - 1], "--quick-exit");
    char path[4096], resources[4096];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, id);
    snprintf(resources, sizeof resources, "file://%s/resources", dir);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) { printf("dlopen failed: %s\n", dlerror()); return 3; }
    LOAD(fmi2Instantiate) LOAD(fmi2SetupExperiment) LOAD(fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationMode) LOAD(fmi2SetReal) LOAD(fmi2GetReal) LOAD(fmi2DoStep)
    LOAD(fmi2Terminate) LOAD(fmi2FreeInstance)
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    /* GUID check is the FMU's business; PythonFMU does not compare it. */
    fmi2Component c = fmi2Instantiate("host", fmi2CoSimulation, "", resources, &cb, fmi2False, fmi2True);
    if (!c) { printf("instantiate failed\n"); return finish(4); }
    fmi2Status st;
    const fmi2ValueReference vT = 0, vu = 3, vy = 4;
    const double one = 1.0;
    double y = 0.0;
    CALL(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0))
    CALL(fmi2SetReal(c, &vT, 1, &T))
    CALL(fmi2EnterInitializationMode(c))
    CALL(fmi2ExitInitializationMode(c))
    CALL(fmi2SetReal(c, &vu, 1, &one))
    for (int k = 0; k < 100; k++) CALL(fmi2DoStep(c, k * 0.01, 0.01, fmi2True))
    CALL(fmi2GetReal(c, &vy, 1, &y))
    printf("y(1.0) = %.17g\n", y);
    fmi2Terminate(c);
    fmi2FreeInstance(c);
    if (do_close) dlclose(lib);
    printf("done\n");
    return finish(0);
}
