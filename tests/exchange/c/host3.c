/* A minimal non-Python FMI 3.0 co-simulation importer: what a C/C++ tool does with our FMI 3.0 FMUs.
 *
 *   host3 [--steps N] [--together] SPEC...      SPEC = UNZIPPED_DIR:MODEL_ID:VR=VALUE,...:OUT_VR,...
 *
 * Twice (rounds 0 and 1): dlopens binaries/x86_64-linux/<id>.so of every SPEC (RTLD_NOW |
 * RTLD_LOCAL), instantiates it, sets the given Float64 values in Instantiated, initialises, steps
 * N x 0.01 s, prints "values <id> <round>: <outputs>", asks what a compliance checker asks (value
 * references 7 to 64 it does not have (a String parameter and the time are 5 and 6), a get in Instantiated, a set of an output, a step after
 * fmi3Terminate; each must return fmi3Error: "strict <id> <round>: <number of errors> of 61"),
 * frees and dlcloses. With --together every FMU is instantiated before any is stepped and they
 * are freed in reverse order. Log messages go out as "log <status> <category>: <message>".
 * Exit codes: 0 ok, 2 usage, 3 dlopen failed, 4 instantiate failed, 5 an FMI call failed.
 */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message)
{
    (void)env;
    printf("log %d %s: %s\n", (int)status, category ? category : "", message);
    fflush(stdout);
}

typedef struct {
    char dir[2048], id[256];
    fmi3ValueReference set_vr[16], out_vr[16];
    double set_val[16];
    int nset, nout;
    void *lib;
    fmi3Instance c;
    fmi3InstantiateCoSimulationTYPE *instantiate;
    fmi3EnterInitializationModeTYPE *enter;
    fmi3ExitInitializationModeTYPE *exit_;
    fmi3SetFloat64TYPE *set;
    fmi3GetFloat64TYPE *get;
    fmi3DoStepTYPE *step;
    fmi3TerminateTYPE *terminate;
    fmi3FreeInstanceTYPE *free_;
} Fmu;

static int parse(const char *spec, Fmu *f)
{
    char buf[4096], *save = NULL;
    snprintf(buf, sizeof buf, "%s", spec);
    char *dir = strtok_r(buf, ":", &save), *id = strtok_r(NULL, ":", &save);
    char *sets = strtok_r(NULL, ":", &save), *outs = strtok_r(NULL, ":", &save);
    if (!dir || !id || !sets || !outs)
        return -1;
    memset(f, 0, sizeof *f);
    snprintf(f->dir, sizeof f->dir, "%s", dir);
    snprintf(f->id, sizeof f->id, "%s", id);
    for (char *s = strtok_r(sets, ",", &save); s && f->nset < 16; s = strtok_r(NULL, ",", &save)) {
        char *eq = strchr(s, '=');
        if (!eq)
            continue;
        f->set_vr[f->nset] = (fmi3ValueReference)strtoul(s, NULL, 10);
        f->set_val[f->nset++] = strtod(eq + 1, NULL);
    }
    for (char *s = strtok_r(outs, ",", &save); s && f->nout < 16; s = strtok_r(NULL, ",", &save))
        f->out_vr[f->nout++] = (fmi3ValueReference)strtoul(s, NULL, 10);
    return 0;
}

#define LOAD(field, name)                                                       \
    if (!(*(void **)&f->field = dlsym(f->lib, #name))) {                        \
        printf("missing symbol %s\n", #name);                                   \
        return 3;                                                               \
    }

static int open_and_instantiate(Fmu *f)
{
    char path[4096], resources[4096];
    snprintf(path, sizeof path, "%s/binaries/x86_64-linux/%s.so", f->dir, f->id);
    snprintf(resources, sizeof resources, "%s/resources/", f->dir);
    f->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!f->lib) {
        printf("dlopen failed: %s\n", dlerror());
        return 3;
    }
    LOAD(instantiate, fmi3InstantiateCoSimulation) LOAD(enter, fmi3EnterInitializationMode)
    LOAD(exit_, fmi3ExitInitializationMode) LOAD(set, fmi3SetFloat64) LOAD(get, fmi3GetFloat64)
    LOAD(step, fmi3DoStep) LOAD(terminate, fmi3Terminate) LOAD(free_, fmi3FreeInstance)
    f->c = f->instantiate(f->id, "", resources, fmi3False, fmi3False, fmi3False, fmi3False, NULL, 0, NULL,
                          logger, NULL);
    if (!f->c) {
        printf("instantiate failed: %s\n", f->id);
        return 4;
    }
    return 0;
}

#define CALL(expr)                                                              \
    if ((st = (expr)) > fmi3Warning) {                                          \
        printf("failed: %s %s -> status %d\n", f->id, #expr, st);               \
        return 5;                                                               \
    }

static int run(Fmu *f, int round, int steps)
{
    fmi3Status st;
    double v[64];
    fmi3ValueReference vr;
    int errors = 0;
    /* in Instantiated: getting is not allowed, setting inputs and parameters is */
    vr = f->out_vr[0];
    errors += f->get(f->c, &vr, 1, v, 1) == fmi3Error;
    CALL(f->set(f->c, f->set_vr, (size_t)f->nset, f->set_val, (size_t)f->nset))
    CALL(f->enter(f->c, fmi3False, 0.0, 0.0, fmi3False, 0.0))
    CALL(f->exit_(f->c))
    for (int k = 0; k < steps; k++) {
        fmi3Boolean event, terminate, early;
        double last;
        CALL(f->step(f->c, k * 0.01, 0.01, fmi3True, &event, &terminate, &early, &last))
        if (last != k * 0.01 + 0.01 || terminate) {
            printf("failed: %s step %d: lastSuccessfulTime %.17g, terminateSimulation %d\n", f->id, k, last, terminate);
            return 5;
        }
    }
    CALL(f->get(f->c, f->out_vr, (size_t)f->nout, v, (size_t)f->nout))
    printf("values %s %d:", f->id, round);
    for (int k = 0; k < f->nout; k++)
        printf(" %.17g", v[k]);
    printf("\n");
    for (vr = 7; vr < 65; vr++)
        errors += f->get(f->c, &vr, 1, v, 1) == fmi3Error;
    errors += f->set(f->c, f->out_vr, 1, v, 1) == fmi3Error;        /* an output cannot be set */
    CALL(f->terminate(f->c))
    fmi3Boolean event, terminate, early;
    double last;
    errors += f->step(f->c, 0.0, 0.01, fmi3True, &event, &terminate, &early, &last) == fmi3Error;
    printf("strict %s %d: %d of 61\n", f->id, round, errors);
    fflush(stdout);
    return 0;
}

static void close_fmu(Fmu *f)
{
    f->free_(f->c);
    dlclose(f->lib);
    f->c = NULL, f->lib = NULL;
}

int main(int argc, char **argv)
{
    int steps = 200, together = 0, a = 1, rc;
    for (; a < argc && !strncmp(argv[a], "--", 2); a++) {
        if (!strcmp(argv[a], "--steps") && a + 1 < argc)
            steps = atoi(argv[++a]);
        else if (!strcmp(argv[a], "--together"))
            together = 1;
    }
    int n = argc - a;
    if (n <= 0) {
        fprintf(stderr, "usage: host3 [--steps N] [--together] DIR:ID:VR=VALUE,...:OUT_VR,...\n");
        return 2;
    }
    Fmu *fmus = calloc((size_t)n, sizeof *fmus);
    for (int k = 0; k < n; k++)
        if (parse(argv[a + k], &fmus[k]) < 0) {
            fprintf(stderr, "bad spec %s\n", argv[a + k]);
            return 2;
        }
    for (int round = 0; round < 2; round++) {
        if (together) {
            for (int k = 0; k < n; k++)
                if ((rc = open_and_instantiate(&fmus[k])))
                    return rc;
            for (int k = 0; k < n; k++)
                if ((rc = run(&fmus[k], round, steps)))
                    return rc;
            for (int k = n - 1; k >= 0; k--)
                close_fmu(&fmus[k]);
        } else {
            for (int k = 0; k < n; k++) {
                if ((rc = open_and_instantiate(&fmus[k])) || (rc = run(&fmus[k], round, steps)))
                    return rc;
                close_fmu(&fmus[k]);
            }
        }
    }
    free(fmus);
    printf("done\n");
    return 0;
}
