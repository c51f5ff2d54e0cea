/* A C FMU that declares canHandleVariableCommunicationStepSize="false" and means it: the first
 * fmi2DoStep fixes the step, and a later one that differs from it (beyond rounding, a relative
 * 1e-9) returns fmi2Error with a message. Output `t` (Real vr 0): the time reached; input `u`
 * (Real vr 1) is copied to output `y` (Real vr 2) at each step. */
#include "fmi2_min.h"

typedef struct {
    fmi2CallbackFunctions cb;
    char name[64];
    double t, h0, u, y;
} Inst;

#define C ((Inst *)c)
fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    if (!cb || strcmp(guid, "{fixed-step-c-fmu}") != 0) return NULL;
    Inst *i = calloc(1, sizeof(Inst));
    i->cb = *cb;
    strncpy(i->name, name ? name : "", sizeof i->name - 1);
    return i;
}
void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean a, fmi2Real b, fmi2Real start, fmi2Boolean d, fmi2Real e) {
    C->t = start;
    return fmi2OK;
}
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    for (size_t k = 0; k < n; k++) v[k] = vr[k] == 0 ? C->t : vr[k] == 1 ? C->u : C->y;
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    for (size_t k = 0; k < n; k++) if (vr[k] == 1) C->u = v[k];
    return fmi2OK;
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean np) {
    if (C->h0 == 0) C->h0 = h;
    double d = h - C->h0;
    if (d < 0) d = -d;
    if (d > 1e-9 * C->h0) {
        if (C->cb.logger) C->cb.logger(C->cb.componentEnvironment, C->name, fmi2Error, "logStatusError",
                                       "fixed communication step %g, got %g at t = %g", C->h0, h, t);
        return fmi2Error;
    }
    C->t = t + h;
    C->y = C->u;
    return fmi2OK;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) NOPE
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) NOPE
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) NOPE
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) NOPE
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) NOPE
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) NOPE
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) NOPE
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) NOPE
