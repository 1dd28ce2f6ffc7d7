/* A plain C program on libcosim's C library (libcosimc, the library cosim-cli is built on), as an
 * Open Simulation Platform user runs an OspSystemStructure.xml.
 *
 *   cosim_host CONFIG.xml NSTEPS SLAVE.VAR ...
 *
 * Creates the execution from the configuration, adds a last-value observer, steps NSTEPS times
 * (libcosim initialises at the first step) and after every step prints "step <k> <v> ...", the
 * named Real variables in the order given. Then destroys the execution and returns from main.
 * Returns 0 ok, 2 usage, 3 a libcosim call failed (its message printed).
 *
 * libcosimpy ships libcosimc.so without its header; these are the declarations of cosim.h
 * (libcosimc, open-simulation-platform) for the few functions used.
 */
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef int64_t cosim_time_point;
typedef uint32_t cosim_value_reference;
typedef int cosim_slave_index;
typedef struct cosim_execution_s cosim_execution;
typedef struct cosim_observer_s cosim_observer;
#define SLAVE_NAME_MAX_SIZE 1024
typedef struct {
    char name[SLAVE_NAME_MAX_SIZE];
    cosim_slave_index index;
} cosim_slave_info;
typedef struct {
    char name[SLAVE_NAME_MAX_SIZE];
    cosim_value_reference reference;
    int type;        /* cosim_variable_type: 0 Real */
    int causality;
    int variability;
} cosim_variable_description;
enum { COSIM_LOG_SEVERITY_ERROR = 4 };

const char *cosim_last_error_message(void);
void cosim_log_set_output_level(int level);
cosim_execution *cosim_osp_config_execution_create(const char *configPath, bool startTimeDefined,
                                                   cosim_time_point startTime);
int cosim_execution_destroy(cosim_execution *execution);
size_t cosim_execution_get_num_slaves(cosim_execution *execution);
int cosim_execution_get_slave_infos(cosim_execution *execution, cosim_slave_info infos[], size_t numSlaves);
int cosim_slave_get_num_variables(cosim_execution *execution, cosim_slave_index slave);
int cosim_slave_get_variables(cosim_execution *execution, cosim_slave_index slave,
                              cosim_variable_description variables[], size_t numVariables);
cosim_observer *cosim_last_value_observer_create(void);
int cosim_execution_add_observer(cosim_execution *execution, cosim_observer *observer);
int cosim_observer_destroy(cosim_observer *observer);
int cosim_execution_step(cosim_execution *execution, size_t numSteps);
int cosim_observer_slave_get_real(cosim_observer *observer, cosim_slave_index slave,
                                  const cosim_value_reference variables[], size_t nv, double values[]);

static int failed(const char *what)
{
    printf("%s failed: %s\n", what, cosim_last_error_message());
    return 3;
}

int main(int argc, char **argv)
{
    if (argc < 4) {
        fprintf(stderr, "usage: cosim_host CONFIG.xml NSTEPS SLAVE.VAR ...\n");
        return 2;
    }
    int nsteps = atoi(argv[2]), nvars = argc - 3;
    cosim_log_set_output_level(COSIM_LOG_SEVERITY_ERROR);
    cosim_execution *ex = cosim_osp_config_execution_create(argv[1], false, 0);
    if (!ex)
        return failed("cosim_osp_config_execution_create");
    size_t nslaves = cosim_execution_get_num_slaves(ex);
    cosim_slave_info *infos = calloc(nslaves, sizeof *infos);
    if (cosim_execution_get_slave_infos(ex, infos, nslaves) < 0)
        return failed("cosim_execution_get_slave_infos");
    cosim_slave_index *slave = calloc(nvars, sizeof *slave);
    cosim_value_reference *vr = calloc(nvars, sizeof *vr);
    for (int k = 0; k < nvars; k++) {
        char *dot = strchr(argv[3 + k], '.');
        int found = 0;
        if (!dot) {
            fprintf(stderr, "bad variable %s (want SLAVE.VAR)\n", argv[3 + k]);
            return 2;
        }
        for (size_t s = 0; s < nslaves && !found; s++) {
            if (strncmp(infos[s].name, argv[3 + k], (size_t)(dot - argv[3 + k])) ||
                infos[s].name[dot - argv[3 + k]])
                continue;
            int nv = cosim_slave_get_num_variables(ex, infos[s].index);
            cosim_variable_description *vars = calloc((size_t)nv, sizeof *vars);
            cosim_slave_get_variables(ex, infos[s].index, vars, (size_t)nv);
            for (int v = 0; v < nv && !found; v++)
                if (!strcmp(vars[v].name, dot + 1)) {
                    slave[k] = infos[s].index, vr[k] = vars[v].reference, found = 1;
                }
            free(vars);
        }
        if (!found) {
            fprintf(stderr, "no variable %s\n", argv[3 + k]);
            return 2;
        }
    }
    cosim_observer *obs = cosim_last_value_observer_create();
    if (!obs || cosim_execution_add_observer(ex, obs) < 0)
        return failed("cosim_execution_add_observer");
    for (int k = 1; k <= nsteps; k++) {
        if (cosim_execution_step(ex, 1) < 0)
            return failed("cosim_execution_step");
        printf("step %d", k);
        for (int v = 0; v < nvars; v++) {
            double value;
            if (cosim_observer_slave_get_real(obs, slave[v], &vr[v], 1, &value) < 0)
                return failed("cosim_observer_slave_get_real");
            printf(" %.17g", value);
        }
        printf("\n");
    }
    if (cosim_execution_destroy(ex) < 0)
        return failed("cosim_execution_destroy");
    cosim_observer_destroy(obs);
    free(infos), free(slave), free(vr);
    printf("done\n");
    fflush(stdout);
    return 0;
}
