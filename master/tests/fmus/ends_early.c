/* A C FMU that ends the run as the Reference FMU `Stair` does: fmi2DoStep returns fmi2Discard
 * with fmi2Terminated once the time reaches the parameter `end_at` (vr 1), having advanced to
 * end_at, which fmi2GetRealStatus(fmi2LastSuccessfulTime) reports; end_at may fall between two
 * communication points or on one. Outputs: `t` (Real vr 0, the time reached), `steps` (Integer
 * vr 0, doSteps taken), `phase` (String vr 0: "running, \"ok\"" then "ended"; a comma and
 * quotes, for the CSV). */
#include "fmi2_min.h"

typedef struct {
    fmi2CallbackFunctions cb;
    char name[64];
    double t, end_at;
    int steps, terminated;
} Inst;

#define C ((Inst *)c)
fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    if (!cb || strcmp(guid, "{ends-early-c-fmu}") != 0) return NULL;
    Inst *i = calloc(1, sizeof(Inst));
    i->cb = *cb;
    strncpy(i->name, name ? name : "", sizeof i->name - 1);
    i->end_at = 1e300;
    return i;
}
void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean a, fmi2Real b, fmi2Real start, fmi2Boolean d, fmi2Real e) {
    C->t = start;
    return fmi2OK;
}
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    for (size_t k = 0; k < n; k++) v[k] = vr[k] == 0 ? C->t : C->end_at;
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    for (size_t k = 0; k < n; k++) if (vr[k] == 1) C->end_at = v[k];
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    for (size_t k = 0; k < n; k++) v[k] = C->steps;
    return fmi2OK;
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    for (size_t k = 0; k < n; k++) v[k] = C->terminated ? "ended" : "running, \"ok\"";
    return fmi2OK;
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean np) {
    if (C->terminated) return fmi2Error;
    C->steps++;
    if (t + h >= C->end_at - 1e-12) {
        C->t = C->end_at < t + h ? C->end_at : t + h;
        C->terminated = 1;
        return fmi2Discard;
    }
    C->t = t + h;
    return fmi2OK;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    if (k != fmi2LastSuccessfulTime) return fmi2Error;
    *v = C->t;
    return fmi2OK;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    if (k != fmi2Terminated) return fmi2Error;
    *v = C->terminated;
    return fmi2OK;
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) NOPE
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) NOPE
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) NOPE
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) NOPE
