/* Leak and memory-error driver for FMI 2.0 co-simulation FMUs (issue 9, item 2).
 *
 * N full life cycles of one FMU binary, each:
 *   instantiate -> setup -> enter init -> set start values -> exit init -> 10 x doStep
 *   -> get every type for a few value references (some of them refused: wrong type / unknown)
 *   -> get FMU state, its size, serialize, deserialize into a new state, set, free both
 *   -> a few refused calls (bad step, stale state, corrupt blob), so the error paths that format
 *      and log messages run too -> terminate -> free instance.
 * Run it under valgrind (tests/valgrind/run.sh); it exits non-zero if a legal call fails or a
 * refused call is accepted.
 *
 * usage: cycles <binary.so> <guid> <cycles> <step> [vr=value ...]   (Real start values)
 *
 * Only the C standard library and dlopen: no Python, no fmpy, so valgrind sees the FMU alone.
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef const char *fmi2String;
typedef char fmi2Byte;
typedef int fmi2Status; /* fmi2OK 0 ... fmi2Error 3 */
enum { fmi2OK = 0, fmi2Warning = 1, fmi2Error = 3 };
enum { fmi2ModelExchange = 0, fmi2CoSimulation = 1 };
enum { fmi2LastSuccessfulTime = 2, fmi2Terminated = 3 };

typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
typedef struct {
    fmi2CallbackLogger logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

typedef fmi2Component (*Instantiate_t)(fmi2String, int, fmi2String, fmi2String, const fmi2CallbackFunctions *,
                                       fmi2Boolean, fmi2Boolean);
typedef void (*FreeInstance_t)(fmi2Component);
typedef fmi2Status (*SetupExperiment_t)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real);
typedef fmi2Status (*Component_t)(fmi2Component);
typedef fmi2Status (*GetReal_t)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *);
typedef fmi2Status (*GetInteger_t)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Integer *);
typedef fmi2Status (*GetString_t)(fmi2Component, const fmi2ValueReference *, size_t, fmi2String *);
typedef fmi2Status (*SetReal_t)(fmi2Component, const fmi2ValueReference *, size_t, const fmi2Real *);
typedef fmi2Status (*SetString_t)(fmi2Component, const fmi2ValueReference *, size_t, const fmi2String *);
typedef fmi2Status (*GetFMUstate_t)(fmi2Component, fmi2FMUstate *);
typedef fmi2Status (*SetFMUstate_t)(fmi2Component, fmi2FMUstate);
typedef fmi2Status (*StateSize_t)(fmi2Component, fmi2FMUstate, size_t *);
typedef fmi2Status (*Serialize_t)(fmi2Component, fmi2FMUstate, fmi2Byte *, size_t);
typedef fmi2Status (*DeSerialize_t)(fmi2Component, const fmi2Byte *, size_t, fmi2FMUstate *);
typedef fmi2Status (*DoStep_t)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
typedef fmi2Status (*SetDebugLogging_t)(fmi2Component, fmi2Boolean, size_t, const fmi2String *);
typedef fmi2Status (*GetRealStatus_t)(fmi2Component, int, fmi2Real *);

static struct {
    Instantiate_t Instantiate;
    FreeInstance_t FreeInstance;
    SetupExperiment_t SetupExperiment;
    Component_t EnterInitializationMode, ExitInitializationMode, Terminate, Reset;
    GetReal_t GetReal;
    GetInteger_t GetInteger, GetBoolean;
    GetString_t GetString;
    SetReal_t SetReal;
    SetString_t SetString;
    GetFMUstate_t GetFMUstate;
    SetFMUstate_t SetFMUstate;
    GetFMUstate_t FreeFMUstate;
    StateSize_t SerializedFMUstateSize;
    Serialize_t SerializeFMUstate;
    DeSerialize_t DeSerializeFMUstate;
    DoStep_t DoStep;
    SetDebugLogging_t SetDebugLogging;
    GetRealStatus_t GetRealStatus;
} F;

static unsigned long messages, calls, failures;

/* The real, variadic logger, as an environment writes it. */
static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String format, ...) {
    char buf[4096];
    va_list ap;
    va_start(ap, format);
    vsnprintf(buf, sizeof buf, format, ap);
    va_end(ap);
    (void)env;
    (void)category;
    (void)status;
    if (strncmp(buf, "fmi2", 4) != 0 && status >= fmi2Warning) {
        fprintf(stderr, "message does not name a function: [%s] %s\n", name ? name : "?", buf);
        failures++;
    }
    messages++;
}

#define EXPECT(call, want)                                                                   \
    do {                                                                                     \
        fmi2Status st_ = (call);                                                             \
        calls++;                                                                             \
        if (st_ != (want)) {                                                                 \
            fprintf(stderr, "%s:%d: %s returned %d, expected %d\n", __FILE__, __LINE__, #call, \
                    st_, (want));                                                            \
            failures++;                                                                      \
        }                                                                                    \
    } while (0)

static void *sym(void *h, const char *name) {
    void *p = dlsym(h, name);
    if (!p) {
        fprintf(stderr, "missing symbol %s\n", name);
        exit(2);
    }
    return p;
}

int main(int argc, char **argv) {
    if (argc < 5) {
        fprintf(stderr, "usage: %s <binary.so> <guid> <cycles> <step> [vr=value ...]\n", argv[0]);
        return 2;
    }
    void *h = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!h) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 2;
    }
    const char *guid = argv[2];
    long cycles = atol(argv[3]);
    double step = atof(argv[4]);
    int nset = argc - 5;
    fmi2ValueReference *set_vr = calloc(nset + 1, sizeof *set_vr);
    fmi2Real *set_val = calloc(nset + 1, sizeof *set_val);
    for (int k = 0; k < nset; k++) {
        if (sscanf(argv[5 + k], "%u=%lf", &set_vr[k], &set_val[k]) != 2) {
            fprintf(stderr, "bad start value %s (want vr=value)\n", argv[5 + k]);
            return 2;
        }
    }

    F.Instantiate = (Instantiate_t)sym(h, "fmi2Instantiate");
    F.FreeInstance = (FreeInstance_t)sym(h, "fmi2FreeInstance");
    F.SetupExperiment = (SetupExperiment_t)sym(h, "fmi2SetupExperiment");
    F.EnterInitializationMode = (Component_t)sym(h, "fmi2EnterInitializationMode");
    F.ExitInitializationMode = (Component_t)sym(h, "fmi2ExitInitializationMode");
    F.Terminate = (Component_t)sym(h, "fmi2Terminate");
    F.Reset = (Component_t)sym(h, "fmi2Reset");
    F.GetReal = (GetReal_t)sym(h, "fmi2GetReal");
    F.GetInteger = (GetInteger_t)sym(h, "fmi2GetInteger");
    F.GetBoolean = (GetInteger_t)sym(h, "fmi2GetBoolean");
    F.GetString = (GetString_t)sym(h, "fmi2GetString");
    F.SetReal = (SetReal_t)sym(h, "fmi2SetReal");
    F.SetString = (SetString_t)sym(h, "fmi2SetString");
    F.GetFMUstate = (GetFMUstate_t)sym(h, "fmi2GetFMUstate");
    F.SetFMUstate = (SetFMUstate_t)sym(h, "fmi2SetFMUstate");
    F.FreeFMUstate = (GetFMUstate_t)sym(h, "fmi2FreeFMUstate");
    F.SerializedFMUstateSize = (StateSize_t)sym(h, "fmi2SerializedFMUstateSize");
    F.SerializeFMUstate = (Serialize_t)sym(h, "fmi2SerializeFMUstate");
    F.DeSerializeFMUstate = (DeSerialize_t)sym(h, "fmi2DeSerializeFMUstate");
    F.DoStep = (DoStep_t)sym(h, "fmi2DoStep");
    F.SetDebugLogging = (SetDebugLogging_t)sym(h, "fmi2SetDebugLogging");
    F.GetRealStatus = (GetRealStatus_t)sym(h, "fmi2GetRealStatus");

    fmi2CallbackFunctions cb = {logger, NULL, NULL, NULL, NULL};
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    unsigned long strings_read = 0;

    for (long n = 0; n < cycles; n++) {
        char name[32];
        snprintf(name, sizeof name, "cycle%ld", n);
        fmi2Component c = F.Instantiate(name, fmi2CoSimulation, guid, "file:///tmp", &cb, 0, n % 50 == 0);
        calls++;
        if (!c) {
            fprintf(stderr, "fmi2Instantiate returned NULL in cycle %ld\n", n);
            return 1;
        }
        /* refused before initialization: a step and a get */
        EXPECT(F.DoStep(c, 0.0, step, 1), fmi2Error);
        EXPECT(F.SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), fmi2OK);
        EXPECT(F.EnterInitializationMode(c), fmi2OK);
        if (nset)
            EXPECT(F.SetReal(c, set_vr, (size_t)nset, set_val), fmi2OK);
        EXPECT(F.ExitInitializationMode(c), fmi2OK);
        double t = 0.0;
        for (int k = 0; k < 10; k++) {
            EXPECT(F.DoStep(c, t, step, 1), fmi2OK);
            t += step;
        }
        /* every getter on two value references that move with the cycle: some are of the
           right type, the rest are refused (wrong type or unknown) -- both paths run */
        fmi2ValueReference vrs[2] = {(fmi2ValueReference)(n % 80), (fmi2ValueReference)(n % 80 + 1)};
        fmi2Real r[2];
        fmi2Integer i[2];
        fmi2String s[2] = {NULL, NULL};
        calls += 4;
        F.GetReal(c, vrs, 2, r);
        F.GetInteger(c, vrs, 2, i);
        F.GetBoolean(c, vrs, 2, i);
        for (int k = 0; k < 2; k++) {
            calls++;
            if (F.GetString(c, &vrs[k], 1, &s[k]) == fmi2OK)
                strings_read += strlen(s[k]); /* valid until the next call on the instance */
        }
        calls++;
        if (F.GetString(c, vrs, 2, s) == fmi2OK)
            strings_read += strlen(s[0]) + strlen(s[1]);
        fmi2ValueReference unknown = 100000u + (unsigned)n;
        EXPECT(F.GetReal(c, &unknown, 1, r), fmi2Error);
        fmi2Real bad = 0.0 / 0.0;
        if (nset)
            EXPECT(F.SetReal(c, set_vr, 1, &bad), fmi2Error);
        EXPECT(F.DoStep(c, t + 1.0, step, 1), fmi2Error); /* wrong communication point */
        fmi2Real last = -1.0;
        EXPECT(F.GetRealStatus(c, fmi2LastSuccessfulTime, &last), fmi2OK);

        /* FMU state: get, serialize, deserialize, set, free */
        fmi2FMUstate st = NULL, st2 = NULL;
        size_t size = 0;
        EXPECT(F.GetFMUstate(c, &st), fmi2OK);
        EXPECT(F.GetFMUstate(c, &st), fmi2OK); /* overwrite in place */
        EXPECT(F.SerializedFMUstateSize(c, st, &size), fmi2OK);
        fmi2Byte *blob = malloc(size ? size : 1);
        EXPECT(F.SerializeFMUstate(c, st, blob, size), fmi2OK);
        EXPECT(F.DeSerializeFMUstate(c, blob, size, &st2), fmi2OK);
        EXPECT(F.DeSerializeFMUstate(c, blob, size, &st2), fmi2OK); /* into the existing one */
        EXPECT(F.DeSerializeFMUstate(c, blob, size - 1, &st2), fmi2Error); /* truncated */
        blob[size / 2] ^= 0x5a;
        fmi2FMUstate st3 = NULL;
        EXPECT(F.DeSerializeFMUstate(c, blob, size, &st3), fmi2Error); /* corrupt */
        free(blob);
        EXPECT(F.SetFMUstate(c, st2), fmi2OK);
        fmi2FMUstate stale = st2;
        EXPECT(F.FreeFMUstate(c, &st2), fmi2OK);
        EXPECT(F.FreeFMUstate(c, &stale), fmi2Error); /* double free */
        EXPECT(F.SetFMUstate(c, stale), fmi2Error);
        EXPECT(F.DoStep(c, t, step, 1), fmi2OK); /* the restored time is t */
        /* every other cycle a state is left for fmi2FreeInstance to free */
        if (n % 2)
            EXPECT(F.FreeFMUstate(c, &st), fmi2OK);
        if (n % 7 == 0) {
            EXPECT(F.Reset(c), fmi2OK);
            EXPECT(F.SetupExperiment(c, 0, 0.0, 0.0, 1, 1.0), fmi2OK);
            EXPECT(F.EnterInitializationMode(c), fmi2OK);
            EXPECT(F.ExitInitializationMode(c), fmi2OK);
            EXPECT(F.DoStep(c, 0.0, 2.0, 1), fmi2Error); /* past the stop time */
            EXPECT(F.DoStep(c, 0.0, step, 1), fmi2OK);
        }
        EXPECT(F.Terminate(c), fmi2OK);
        EXPECT(F.Terminate(c), fmi2Error);
        F.FreeInstance(c);
        calls++;
    }
    F.FreeInstance(NULL);
#ifdef LEAK_CONTROL
    /* a deliberate definite leak: proves that the valgrind run really fails on one */
    {
        static char *volatile lost;
        lost = malloc(4242);
        memset(lost, 1, 4242);
        lost = NULL;
    }
#endif
    clock_gettime(CLOCK_MONOTONIC, &t1);
    double secs = (t1.tv_sec - t0.tv_sec) + 1e-9 * (t1.tv_nsec - t0.tv_nsec);
    printf("cycles=%ld calls=%lu messages=%lu string_bytes=%lu failures=%lu seconds=%.2f\n", cycles, calls,
           messages, strings_read, failures, secs);
    free(set_vr);
    free(set_val);
    dlclose(h);
    return failures ? 1 : 0;
}
