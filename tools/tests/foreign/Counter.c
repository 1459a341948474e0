/* Counter: a small FMI 2.0 Co-Simulation FMU that is not ours, for the master's tests
   (tools/tests/master_foreign.rs builds it for linux64, tests/python/test_win64.py for win64 too).
   Its logger calls carry printf arguments, one message longer than the master's first buffer. */
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef unsigned int fmi2ValueReference;
typedef int fmi2Status;
typedef void (*Logger)(void *, const char *, fmi2Status, const char *, const char *, ...);
typedef struct {
    Logger logger;
    void *allocateMemory;
    void *freeMemory;
    void *stepFinished;
    void *componentEnvironment;
} Callbacks;

typedef struct {
    Callbacks cb;
    char name[64];
    double k, y, time;
    int n, fail_at, increment, even, hold, fatal;
} Counter;

/* Real: 0 k (parameter), 1 y (output) = k * time.
   Integer: 0 n (output, steps counted), 1 fail_at (parameter), 2 increment (input).
   Boolean: 0 even (output), 1 hold (input), 2 fatal (parameter). */

fmi2Component fmi2Instantiate(const char *name, int type, const char *guid, const char *res,
                              const Callbacks *cb, int visible, int loggingOn) {
    if (type != 1 || strcmp(guid, "{counter-1}") != 0) return NULL;
    Counter *c = calloc(1, sizeof(Counter));
    c->cb = *cb;
    strncpy(c->name, name, 63);
    c->k = 2.0; c->fail_at = -1; c->increment = 1; c->even = 1;
    return c;
}
void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, int tolDef, double tol, double start, int stopDef,
                               double stop) { ((Counter *)c)->time = start; return 0; }
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return 0; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Counter *s = c; s->y = s->k * s->time; return 0;
}
fmi2Status fmi2Terminate(fmi2Component c) { return 0; }
fmi2Status fmi2DoStep(fmi2Component c, double t, double h, int noSet) {
    Counter *s = c;
    if (s->n + s->increment == s->fail_at && !s->hold) {
        if (s->fatal)  /* longer than the logger's first buffer: 3000 spaces padding */
            s->cb.logger(s->cb.componentEnvironment, s->name, 4, "logStatusFatal",
                         "step %d is fatal:%*s end", s->fail_at, 3000, "");
        else
            s->cb.logger(s->cb.componentEnvironment, s->name, 3, "logStatusError",
                         "step %d of %s failed at t = %g (k = %.2f, %s, %zu bytes, %lld)",
                         s->fail_at, s->name, t, s->k, "100%", (size_t)64, (long long)1 << 40);
        return s->fatal ? 4 : 3;
    }
    if (!s->hold) s->n += s->increment;
    s->even = (s->n % 2) == 0;
    s->time = t + h;
    s->y = s->k * s->time;
    return 0;
}
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference *vr, size_t n, double *v) {
    Counter *s = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 0) v[i] = s->k; else if (vr[i] == 1) v[i] = s->y; else return 3;
    }
    return 0;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference *vr, size_t n, const double *v) {
    Counter *s = c;
    for (size_t i = 0; i < n; i++) { if (vr[i] == 0) s->k = v[i]; else return 3; }
    return 0;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference *vr, size_t n, int *v) {
    Counter *s = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 0) v[i] = s->n; else if (vr[i] == 1) v[i] = s->fail_at;
        else if (vr[i] == 2) v[i] = s->increment; else return 3;
    }
    return 0;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference *vr, size_t n, const int *v) {
    Counter *s = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 1) s->fail_at = v[i]; else if (vr[i] == 2) s->increment = v[i]; else return 3;
    }
    return 0;
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference *vr, size_t n, int *v) {
    Counter *s = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 0) v[i] = s->even; else if (vr[i] == 1) v[i] = s->hold;
        else if (vr[i] == 2) v[i] = s->fatal; else return 3;
    }
    return 0;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference *vr, size_t n, const int *v) {
    Counter *s = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 1) s->hold = v[i] != 0; else if (vr[i] == 2) s->fatal = v[i] != 0; else return 3;
    }
    return 0;
}
