/* The native 3-FMU loop of `make bench` (case `native`), hand-written: the upper bound a master
 * can reach on these FMUs.
 *
 *   native_loop PLANT.so CTRL.so SAT.so N_STEPS [log]
 *
 * dlopens the three FMI 2.0 co-simulation libraries (the C lag, the P controller with a sine
 * reference and the saturation of tests/exchange/c/), sets the bench's parameters, and runs
 * N_STEPS Gauss-Seidel steps of h = 1 ms with the calls the master makes per step (plant get y;
 * controller set y, get u; saturation set u, get y; plant set u; three doSteps), recording
 * t, plant.y, ctrl.u, sat.y every 10th step into a preallocated array. Prints
 * "steps_per_s <rate>" and the last recorded row (timed: the loop only, not the set-up), then
 * "cpu_steps_per_s <rate>", the same in the process's CPU time.
 *
 * With `log` the FMUs are instantiated with logging on, as the master instantiates them, and the
 * logger does what a careful C master does with a message: format it (vsnprintf), count it by
 * status, print it only from Warning on; "messages <n>" is printed too (case `native_logs`).
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2Functions.h"

typedef struct {
    fmi2SetRealTYPE *set;
    fmi2GetRealTYPE *get;
    fmi2DoStepTYPE *step;
    fmi2Component c;
} Fmu;

static long counts[6];
static char last[1024];

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    va_list ap;
    va_start(ap, message);
    vsnprintf(last, sizeof last, message, ap);
    va_end(ap);
    counts[status >= 0 && status < 6 ? status : 5]++;
    if (status >= fmi2Warning)
        fprintf(stderr, "log %s %d: %s\n", name, (int)status, last);
}

static fmi2Boolean logging_on = fmi2False;

static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

static int open_fmu(Fmu *f, const char *path, const char *name, const fmi2ValueReference *vr,
                    const double *values, size_t n) {
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen failed: %s\n", dlerror()); return 1; }
    fmi2InstantiateTYPE *inst = (fmi2InstantiateTYPE *)dlsym(lib, "fmi2Instantiate");
    fmi2SetupExperimentTYPE *setup = (fmi2SetupExperimentTYPE *)dlsym(lib, "fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE *enter = (fmi2EnterInitializationModeTYPE *)dlsym(lib, "fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE *leave = (fmi2ExitInitializationModeTYPE *)dlsym(lib, "fmi2ExitInitializationMode");
    f->set = (fmi2SetRealTYPE *)dlsym(lib, "fmi2SetReal");
    f->get = (fmi2GetRealTYPE *)dlsym(lib, "fmi2GetReal");
    f->step = (fmi2DoStepTYPE *)dlsym(lib, "fmi2DoStep");
    if (!inst || !setup || !enter || !leave || !f->set || !f->get || !f->step) {
        fprintf(stderr, "%s: missing FMI 2.0 symbols\n", path);
        return 1;
    }
    f->c = inst(name, fmi2CoSimulation, "", "", &callbacks, fmi2False, logging_on);
    if (!f->c || setup(f->c, fmi2False, 0.0, 0.0, fmi2False, 0.0) > fmi2Warning
        || f->set(f->c, vr, n, values) > fmi2Warning || enter(f->c) > fmi2Warning || leave(f->c) > fmi2Warning) {
        fprintf(stderr, "%s: set-up failed\n", path);
        return 1;
    }
    return 0;
}

#define CALL(expr) if ((expr) > fmi2Warning) { fprintf(stderr, "failed at step %ld: %s\n", k, #expr); return 5; }

int main(int argc, char **argv) {
    if (argc != 5 && !(argc == 6 && strcmp(argv[5], "log") == 0)) {
        fprintf(stderr, "usage: native_loop PLANT.so CTRL.so SAT.so N_STEPS [log]\n");
        return 2;
    }
    long n = atol(argv[4]);
    logging_on = argc == 6 ? fmi2True : fmi2False;
    Fmu plant, ctrl, sat;
    static const fmi2ValueReference plant_p[] = {0, 1}, ctrl_p[] = {0, 1, 2}, sat_p[] = {0, 1};
    static const double plant_v[] = {0.5, 1.0}, ctrl_v[] = {4.0, 1.0, 3.0}, sat_v[] = {-2.0, 2.0};
    if (open_fmu(&plant, argv[1], "plant", plant_p, plant_v, 2) || open_fmu(&ctrl, argv[2], "ctrl", ctrl_p, ctrl_v, 3)
        || open_fmu(&sat, argv[3], "sat", sat_p, sat_v, 2))
        return 3;
    const fmi2ValueReference y_plant = 4, u_plant = 3, y_ctrl = 3, u_ctrl = 4, u_sat = 2, y_sat = 3;
    const double h = 0.001;
    long rows = n / 10 + 1, r = 0;
    double *rec = (double *)malloc(sizeof(double) * 4 * rows);
    double yp, uc, ys;
    struct timespec a, b, ca, cb;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ca);
    clock_gettime(CLOCK_MONOTONIC, &a);
    long k;
    for (k = 0; k < n; k++) {
        double t = k * h;
        CALL(plant.get(plant.c, &y_plant, 1, &yp))
        CALL(ctrl.set(ctrl.c, &y_ctrl, 1, &yp))
        CALL(ctrl.get(ctrl.c, &u_ctrl, 1, &uc))
        CALL(sat.set(sat.c, &u_sat, 1, &uc))
        CALL(sat.get(sat.c, &y_sat, 1, &ys))
        if (k % 10 == 0) {
            double *row = rec + 4 * r++;
            row[0] = t; row[1] = yp; row[2] = uc; row[3] = ys;
        }
        CALL(plant.set(plant.c, &u_plant, 1, &ys))
        CALL(plant.step(plant.c, t, h, fmi2True))
        CALL(ctrl.step(ctrl.c, t, h, fmi2True))
        CALL(sat.step(sat.c, t, h, fmi2True))
    }
    clock_gettime(CLOCK_MONOTONIC, &b);
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &cb);
    double wall = (b.tv_sec - a.tv_sec) + 1e-9 * (b.tv_nsec - a.tv_nsec);
    double cpu = (cb.tv_sec - ca.tv_sec) + 1e-9 * (cb.tv_nsec - ca.tv_nsec);
    double *last_row = rec + 4 * (r - 1);
    printf("steps_per_s %.6g\nlast_row %.17g %.17g %.17g %.17g\n", n / wall, last_row[0], last_row[1], last_row[2],
           last_row[3]);
    printf("cpu_steps_per_s %.6g\n", n / cpu);
    printf("messages %ld\n", counts[0] + counts[1] + counts[2] + counts[3] + counts[4] + counts[5]);
    free(rec);
    return 0;
}
