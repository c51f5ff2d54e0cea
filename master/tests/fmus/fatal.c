/* A minimal FMI 2.0 co-simulation FMU written in C, for the master's fault tests: it counts
 * time in output `t` (vr 0) and returns fmi2Fatal from fmi2DoStep once t reaches the parameter
 * `fatal_at` (vr 1), with a log message. Another exporter than ours, by construction. */
#include "fmi2_min.h"
#include <unistd.h>
#include <signal.h>
#include <stdio.h>

typedef struct {
    fmi2CallbackFunctions cb;
    char name[64];
    double t, fatal_at;
} Inst;

#define C ((Inst *)c)
fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    if (!cb || strcmp(guid, "{fatal-c-fmu}") != 0) return NULL;
    Inst *i = calloc(1, sizeof(Inst));
    i->cb = *cb;
    strncpy(i->name, name ? name : "", sizeof i->name - 1);
    i->fatal_at = 1e300;
    return i;
}
void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean a, fmi2Real b, fmi2Real start, fmi2Boolean d, fmi2Real e) {
    C->t = start;
    return fmi2OK;
}
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    for (size_t k = 0; k < n; k++) v[k] = vr[k] == 0 ? C->t : C->fatal_at;
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    for (size_t k = 0; k < n; k++) if (vr[k] == 1) C->fatal_at = v[k];
    return fmi2OK;
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean np) {
    if (t + h >= C->fatal_at - 1e-12) {
#ifdef ABORTS
        abort(); /* built with -DABORTS: the process dies inside fmi2DoStep */
#endif
#ifdef HANGS
        for (;;) pause(); /* built with -DHANGS: stuck inside fmi2DoStep, deaf to SIGTERM */
#endif
#ifdef KILLED
        /* built with -DKILLED: chatter on stderr, then a death no handler sees (as the OOM
         * killer deals it) */
        fputs("fatal.c: some unrelated chatter\n", stderr);
        kill(getpid(), SIGKILL);
#endif
        if (C->cb.logger) C->cb.logger(C->cb.componentEnvironment, C->name, fmi2Fatal, "logStatusFatal",
                                       "unrecoverable fault at t = %g", t + h);
        return fmi2Fatal;
    }
    C->t = t + h;
    return fmi2OK;
}
/* The rest is fmi2_min.h's; these have no variable of theirs here. */
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) NOPE
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) NOPE
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) NOPE
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) NOPE
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) NOPE
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) NOPE
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) NOPE
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) NOPE
