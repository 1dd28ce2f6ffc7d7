/* A plain C FMI 2.0 importer for several FMUs in one process, as a C/C++ tool loads them.
 *
 *   fmus_host [--steps N] [--together] [--keep-loaded] DIR:ID:H:VR,VR,... ...
 *
 * Two rounds. In each round every FMU (the unzipped DIR, model identifier ID) is dlopened with
 * RTLD_NOW | RTLD_LOCAL, instantiated as co-simulation, initialised with its start values,
 * stepped N times by H seconds (t = k H) and its Reals VR,... read after the last step; then it
 * is terminated, freed and dlclosed (--keep-loaded: not dlclosed). One FMU after another, or with
 * --together all of them at once, instantiated in turn and stepped in lockstep. The second round
 * instantiates everything again and must read the same values, bit for bit.
 *
 * Prints "log <status> <category>: <message>" for every FMU log message and "values <ID>
 * <round>: v ..." per FMU and round. Returns from main: 0 ok, 2 usage, 3 dlopen failed, 4
 * instantiate failed, 5 an FMI call failed, 6 the rounds differ.
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define MAX_FMUS 512
#define MAX_VRS 256

typedef struct {
    char dir[2048], id[256];
    fmi2ValueReference vr[MAX_VRS];
    size_t nvr;
    double h;
    double values[2][MAX_VRS];
    void *lib;
    fmi2Component c;
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_;
    fmi2DoStepTYPE *step;
    fmi2GetRealTYPE *get;
    fmi2TerminateTYPE *terminate;
    fmi2FreeInstanceTYPE *free_;
} Fmu;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    char buf[8192];
    va_list ap;
    (void)env;
    va_start(ap, message);
    vsnprintf(buf, sizeof buf, message, ap);
    va_end(ap);
    printf("log %d %s: [%s] %s\n", (int)status, category ? category : "", name ? name : "", buf);
    fflush(stdout);
}

static fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};

static int load(Fmu *f)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", f->dir, f->id);
    f->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!f->lib) {
        printf("dlopen failed: %s\n", dlerror());
        return 3;
    }
#define SYM(field, name)                                                 \
    *(void **)&f->field = dlsym(f->lib, name);                           \
    if (!f->field) {                                                     \
        printf("%s: missing symbol %s\n", f->id, name);                  \
        return 3;                                                        \
    }
    SYM(instantiate, "fmi2Instantiate") SYM(setup, "fmi2SetupExperiment")
    SYM(enter, "fmi2EnterInitializationMode") SYM(exit_, "fmi2ExitInitializationMode")
    SYM(step, "fmi2DoStep") SYM(get, "fmi2GetReal") SYM(terminate, "fmi2Terminate")
    SYM(free_, "fmi2FreeInstance")
#undef SYM
    return 0;
}

static int start(Fmu *f, int round)
{
    char resources[4200], name[300];
    snprintf(resources, sizeof resources, "file://%s/resources", f->dir);
    snprintf(name, sizeof name, "%s_%d", f->id, round);
    f->c = f->instantiate(name, fmi2CoSimulation, "", resources, &cb, fmi2False, fmi2False);
    if (!f->c) {
        printf("%s: instantiate failed\n", f->id);
        return 4;
    }
    fmi2Status st;
    if ((st = f->setup(f->c, fmi2False, 0.0, 0.0, fmi2False, 0.0)) > fmi2Warning ||
        (st = f->enter(f->c)) > fmi2Warning || (st = f->exit_(f->c)) > fmi2Warning) {
        printf("%s: initialisation failed (status %d)\n", f->id, (int)st);
        return 5;
    }
    return 0;
}

static int step(Fmu *f, int k)
{
    fmi2Status st = f->step(f->c, k * f->h, f->h, fmi2True);
    if (st > fmi2Warning) {
        printf("%s: doStep %d failed (status %d)\n", f->id, k, (int)st);
        return 5;
    }
    return 0;
}

static int finish(Fmu *f, int round, int keep)
{
    fmi2Status st = f->get(f->c, f->vr, f->nvr, f->values[round]);
    if (st > fmi2Warning) {
        printf("%s: getReal failed (status %d)\n", f->id, (int)st);
        return 5;
    }
    printf("values %s %d:", f->id, round);
    for (size_t k = 0; k < f->nvr; k++)
        printf(" %.17g", f->values[round][k]);
    printf("\n");
    if (f->terminate(f->c) > fmi2Warning) {
        printf("%s: terminate failed\n", f->id);
        return 5;
    }
    f->free_(f->c);
    f->c = NULL;
    if (!keep) {
        dlclose(f->lib);
        f->lib = NULL;
    }
    return 0;
}

int main(int argc, char **argv)
{
    static Fmu fmus[MAX_FMUS];
    int n = 0, steps = 200, together = 0, keep = 0, rc;
    for (int a = 1; a < argc; a++) {
        if (!strcmp(argv[a], "--steps") && a + 1 < argc) {
            steps = atoi(argv[++a]);
        } else if (!strcmp(argv[a], "--together")) {
            together = 1;
        } else if (!strcmp(argv[a], "--keep-loaded")) {
            keep = 1;
        } else if (n >= MAX_FMUS) {
            fprintf(stderr, "more than %d FMUs given: raise MAX_FMUS\n", MAX_FMUS);
            return 2;
        } else {
            Fmu *f = &fmus[n++];
            char *spec = argv[a], *c1 = strchr(spec, ':'), *c2 = c1 ? strchr(c1 + 1, ':') : NULL;
            char *c3 = c2 ? strchr(c2 + 1, ':') : NULL;
            if (!c3) {
                fprintf(stderr, "bad FMU spec %s (want DIR:ID:H:VR,...)\n", spec);
                return 2;
            }
            snprintf(f->dir, sizeof f->dir, "%.*s", (int)(c1 - spec), spec);
            snprintf(f->id, sizeof f->id, "%.*s", (int)(c2 - c1 - 1), c1 + 1);
            f->h = strtod(c2 + 1, NULL);
            for (char *p = c3 + 1; *p && f->nvr < MAX_VRS;) {
                f->vr[f->nvr++] = (fmi2ValueReference)strtoul(p, &p, 10);
                if (*p == ',')
                    p++;
            }
        }
    }
    if (!n) {
        fprintf(stderr, "usage: fmus_host [--steps N] [--together] [--keep-loaded] DIR:ID:H:VR,... ...\n");
        return 2;
    }
    for (int round = 0; round < 2; round++) {
        if (together) {
            for (int i = 0; i < n; i++)
                if ((!fmus[i].lib && (rc = load(&fmus[i]))) || (rc = start(&fmus[i], round)))
                    return rc;
            for (int k = 0; k < steps; k++)
                for (int i = 0; i < n; i++)
                    if ((rc = step(&fmus[i], k)))
                        return rc;
            /* freed in another order than instantiated */
            for (int i = n - 1; i >= 0; i--)
                if ((rc = finish(&fmus[i], round, keep)))
                    return rc;
        } else {
            for (int i = 0; i < n; i++) {
                if ((!fmus[i].lib && (rc = load(&fmus[i]))) || (rc = start(&fmus[i], round)))
                    return rc;
                for (int k = 0; k < steps; k++)
                    if ((rc = step(&fmus[i], k)))
                        return rc;
                if ((rc = finish(&fmus[i], round, keep)))
                    return rc;
            }
        }
    }
    for (int i = 0; i < n; i++)
        if (memcmp(fmus[i].values[0], fmus[i].values[1], fmus[i].nvr * sizeof(double))) {
            printf("%s: the second round read other values than the first\n", fmus[i].id);
            return 6;
        }
    printf("done\n");
    fflush(stdout);
    return 0;
}
