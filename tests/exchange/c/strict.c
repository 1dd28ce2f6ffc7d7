/* What a compliance checker asks of an FMI 2.0 co-simulation FMU at its boundary, asked of lag.fmu.
 *
 *   strict UNZIPPED_LAG_DIR
 *
 * lag's variables: T (vr 0, fixed parameter), u (vr 3, input), y (vr 4, output), unit (vr 5, String
 * parameter, after the ports). Each check
 * prints "check <name> -> <status>"; the FMU's log messages are printed as "log <status>
 * <category>: <message>". Returns 0 once every check ran (the test judges the statuses).
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    char buf[8192];
    va_list ap;
    (void)env, (void)name;
    va_start(ap, message);
    vsnprintf(buf, sizeof buf, message, ap);
    va_end(ap);
    printf("log %d %s: %s\n", (int)status, category ? category : "", buf);
    fflush(stdout);
}

#define CHECK(name, expr)                                  \
    do {                                                   \
        fmi2Status st_ = (expr);                           \
        printf("check %s -> %d\n", name, (int)st_);        \
        fflush(stdout);                                    \
    } while (0)

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: strict DIR\n");
        return 2;
    }
    char path[4096], resources[4096];
    snprintf(path, sizeof path, "%s/binaries/linux64/lag.so", argv[1]);
    snprintf(resources, sizeof resources, "file://%s/resources", argv[1]);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        printf("dlopen failed: %s\n", dlerror());
        return 3;
    }
    fmi2InstantiateTYPE *instantiate = (fmi2InstantiateTYPE *)dlsym(lib, "fmi2Instantiate");
    fmi2SetupExperimentTYPE *setup = (fmi2SetupExperimentTYPE *)dlsym(lib, "fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE *enter = (fmi2EnterInitializationModeTYPE *)dlsym(lib, "fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE *exit_ = (fmi2ExitInitializationModeTYPE *)dlsym(lib, "fmi2ExitInitializationMode");
    fmi2DoStepTYPE *step = (fmi2DoStepTYPE *)dlsym(lib, "fmi2DoStep");
    fmi2GetRealTYPE *getr = (fmi2GetRealTYPE *)dlsym(lib, "fmi2GetReal");
    fmi2SetRealTYPE *setr = (fmi2SetRealTYPE *)dlsym(lib, "fmi2SetReal");
    fmi2GetIntegerTYPE *geti = (fmi2GetIntegerTYPE *)dlsym(lib, "fmi2GetInteger");
    fmi2SetBooleanTYPE *setb = (fmi2SetBooleanTYPE *)dlsym(lib, "fmi2SetBoolean");
    fmi2GetStringTYPE *gets = (fmi2GetStringTYPE *)dlsym(lib, "fmi2GetString");
    fmi2TerminateTYPE *terminate = (fmi2TerminateTYPE *)dlsym(lib, "fmi2Terminate");
    fmi2FreeInstanceTYPE *free_ = (fmi2FreeInstanceTYPE *)dlsym(lib, "fmi2FreeInstance");
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = instantiate("strict", fmi2CoSimulation, "", resources, &cb, fmi2False, fmi2False);
    if (!c) {
        printf("instantiate failed\n");
        return 4;
    }
    const fmi2ValueReference vT = 0, vu = 3, vy = 4;
    double x = 0.25, y = -1.0;
    fmi2Integer i = 0;
    fmi2Boolean b = fmi2True;
    fmi2String s = NULL;
    CHECK("doStep-before-initialisation", step(c, 0.0, 0.01, fmi2True));
    CHECK("getReal-y-when-instantiated", getr(c, &vy, 1, &y));
    CHECK("setReal-T-when-instantiated", setr(c, &vT, 1, &x));
    CHECK("setupExperiment", setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    CHECK("exitInitializationMode-before-enter", exit_(c));
    CHECK("enterInitializationMode", enter(c));
    CHECK("exitInitializationMode", exit_(c));
    CHECK("setupExperiment-after-initialisation", setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    int unknown_errors = 0;
    for (fmi2ValueReference r = 5; r <= 63; r++) {
        double v = 0.0;
        if (getr(c, &r, 1, &v) == fmi2Error)
            unknown_errors++;
    }
    printf("check getReal-unknown-5-to-63 errors %d\n", unknown_errors);
    fmi2ValueReference mixed[2] = {vy, 17};
    double two[2];
    CHECK("getReal-y-and-17", getr(c, mixed, 2, two));
    CHECK("setReal-unknown-99", setr(c, (fmi2ValueReference[]){99}, 1, &x));
    CHECK("setReal-T-after-initialisation", setr(c, &vT, 1, &x));
    CHECK("setReal-output-y", setr(c, &vy, 1, &x));
    CHECK("getInteger-of-a-Real", geti(c, &vT, 1, &i));
    CHECK("setBoolean-of-a-Real", setb(c, &vu, 1, &b));
    CHECK("getString-unknown", gets(c, &vT, 1, &s));
    double one = 1.0;
    CHECK("setReal-u", setr(c, &vu, 1, &one));
    for (int k = 0; k < 100; k++)
        if (step(c, k * 0.01, 0.01, fmi2True) != fmi2OK) {
            printf("step %d failed\n", k);
            return 5;
        }
    CHECK("getReal-y", getr(c, &vy, 1, &y));
    printf("y(1.0) = %.17g\n", y);
    CHECK("terminate", terminate(c));
    CHECK("doStep-after-terminate", step(c, 1.0, 0.01, fmi2True));
    free_(c);
    dlclose(lib);
    printf("done\n");
    return 0;
}
