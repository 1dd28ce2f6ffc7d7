/* The C lag of lag.c, misbehaving as a third-party FMU may (issue 24): one fault per build, chosen
 * by a compile-time switch, from the first step starting at or after t_bad (default 0.5 s):
 *
 *   -DBAD_SEGV_STEP       fmi2DoStep writes through a null pointer (SIGSEGV)
 *   -DBAD_EXIT0_STEP      fmi2DoStep calls exit(0)
 *   -DBAD_HANG_STEP       fmi2DoStep never returns (sleeps in a loop, in native code)
 *   -DBAD_SLOW_STEP       fmi2DoStep takes 20 ms per step (it turns slow mid-run)
 *   -DBAD_EXIT3_INSTANTIATE   fmi2Instantiate calls exit(3)
 *   -DBAD_ABORT_FREE      fmi2FreeInstance calls abort() (SIGABRT)
 *
 *   vr 0  T  parameter s   time constant (> 0)      vr 3  u      input
 *   vr 1  K  parameter 1   static gain              vr 4  y      output (state x)
 *   vr 2  x0 parameter     initial output           vr 5  t_bad  parameter s
 */
#define N_REALS 6
#define N_STATES 1
enum { T_, K_, X0_, U_, Y_, T_BAD_ };
static const double START[N_REALS] = {1.0, 1.0, 0.0, 0.0, 0.0, 0.5};

#include <signal.h>
#include <stdlib.h>
#include <time.h>

#ifdef BAD_EXIT3_INSTANTIATE
#define CS_ON_INSTANTIATE exit(3)
#endif
#ifdef BAD_ABORT_FREE
#define CS_ON_FREE abort()
#endif

#include "fmi2_cs.h"

static int model_init(Model *m, char *msg, size_t len) {
    m->x[0] = m->r[X0_];
    if (!(m->r[T_] > 0 && isfinite(m->r[T_]))) {
        snprintf(msg, len, "T: expected a finite time constant > 0 s, got %g", m->r[T_]);
        return 1;
    }
    return 0;
}

static void model_outputs(Model *m) { m->r[Y_] = m->x[0]; }

static void nap(long ns) {
    struct timespec d = {0, ns};
    nanosleep(&d, NULL);
}

static void model_step(Model *m, double h) {
    if (m->time >= m->r[T_BAD_]) {
#ifdef BAD_SEGV_STEP
        *(volatile int *)NULL = 1;
#endif
#ifdef BAD_EXIT0_STEP
        exit(0);
#endif
#ifdef BAD_HANG_STEP
        fprintf(stderr, "bad_cs: fmi2DoStep hangs from t = %g\n", m->time);   /* what a test waits for */
        fflush(stderr);
        for (;;)
            nap(50000000);
#endif
#ifdef BAD_SLOW_STEP
        nap(20000000);
#endif
    }
    double a = exp(-h / m->r[T_]);
    m->x[0] = m->x[0] * a + m->r[K_] * m->r[U_] * (1.0 - a);
}
