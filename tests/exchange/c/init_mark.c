/* A feedthrough whose output tells initialisation mode from stepping: y = u + mark while in
 * initialisation mode, y = u after fmi2ExitInitializationMode (a model may compute its outputs in
 * initialisation mode from other equations than later: FMI 2.0 only defines an output's value in
 * the mode it is read in). A master that takes tick 0's y from initialisation mode instead of
 * reading it again records u + mark at t0.
 *
 *   vr 0  mark  parameter  the offset of y in initialisation mode
 *   vr 1  u     input
 *   vr 2  y     output     u (+ mark in initialisation mode)
 */
#define N_REALS 3
#define N_STATES 1
enum { MARK_, U_, Y_ };
static const double START[N_REALS] = {1000.0, 0.0, 0.0};

#include "fmi2_cs.h"

static int model_init(Model *m, char *msg, size_t len) { return 0; }

static void model_outputs(Model *m) { m->r[Y_] = m->r[U_] + (m->initialized ? 0.0 : m->r[MARK_]); }

static void model_step(Model *m, double h) {}
