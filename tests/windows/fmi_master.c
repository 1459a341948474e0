/* A small FMI 2.0 Co-Simulation master in C, built for both platforms from this one source: with
 * mingw-w64 for win64 (LoadLibrary/GetProcAddress, run under wine) and with gcc for linux64
 * (dlopen/dlsym). tests/python/test_win64.py runs both on the same FMU and compares their output,
 * which prints every double as its 64 bits in hex, so equal output means bit-identical results.
 *
 * Usage: fmi_master LIBRARY GUID RESOURCE_URI [--panic | --panic3]
 * (LIBRARY: binaries/<platform>/InvertedPendulumLqr.{dll,so} of the unpacked FMU. --panic: LIBRARY
 * is the test-only build with pendulumTestPanic; only the panic is run. --panic3: the same through
 * FMI 3.0 (pendulumTestPanic3, on an fmi3InstantiateCoSimulation instance; GUID is the
 * instantiation token, the same string).)
 */
#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#ifdef _WIN32
#include <windows.h>
#else
#include <dlfcn.h>
#endif

/* The FMI 2.0 C types this master needs (fmi2TypesPlatform.h, fmi2FunctionTypes.h). */
typedef void *fmi2Component;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Boolean;
typedef int fmi2Status; /* 0 OK, 1 Warning, 2 Discard, 3 Error, 4 Fatal, 5 Pending */
typedef int fmi2StatusKind;
enum { fmi2CoSimulation = 1, fmi2Terminated = 3, fmi2LastSuccessfulTime = 2 };
typedef struct {
    void (*logger)(void *, const char *, fmi2Status, const char *, const char *, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(void *, fmi2Status);
    void *componentEnvironment;
} fmi2CallbackFunctions;

typedef fmi2Component (*Instantiate)(const char *, int, const char *, const char *,
                                     const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
typedef void (*FreeInstance)(fmi2Component);
typedef fmi2Status (*SetupExperiment)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real,
                                      fmi2Boolean, fmi2Real);
typedef fmi2Status (*Simple)(fmi2Component);
typedef fmi2Status (*Reals)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *);
typedef fmi2Status (*SetReals)(fmi2Component, const fmi2ValueReference *, size_t,
                               const fmi2Real *);
typedef fmi2Status (*DoStep)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
typedef fmi2Status (*RealStatus)(fmi2Component, fmi2StatusKind, fmi2Real *);
typedef fmi2Status (*BooleanStatus)(fmi2Component, fmi2StatusKind, fmi2Boolean *);
typedef fmi2Status (*DeSerialize)(fmi2Component, const char *, size_t, fmi2FMUstate *);

/* The FMI 3.0 C types of the FMI 3.0 panic probe (fmi3PlatformTypes.h, fmi3FunctionTypes.h):
 * fmi3Boolean is C's bool, fmi3Status an int-sized enum, the logger has no format. */
typedef void *fmi3Instance;
typedef int fmi3Status;
typedef void (*LogMessage3)(void *, fmi3Status, const char *, const char *);
typedef fmi3Instance (*Instantiate3)(const char *, const char *, const char *, bool, bool, bool,
                                     bool, const unsigned int *, size_t, void *, LogMessage3,
                                     void *);
typedef fmi3Status (*EnterInitialization3)(fmi3Instance, bool, double, double, bool, double);
typedef fmi3Status (*Simple3)(fmi3Instance);
typedef fmi3Status (*DoStep3)(fmi3Instance, double, double, bool, bool *, bool *, bool *,
                              double *);
typedef void (*FreeInstance3)(fmi3Instance);

static struct {
    Instantiate instantiate;
    FreeInstance free_instance;
    SetupExperiment setup;
    Simple enter_init, exit_init, terminate;
    Reals get_real;
    SetReals set_real;
    DoStep do_step;
    RealStatus get_real_status;
    BooleanStatus get_boolean_status;
    DeSerialize deserialize;
} api;

static const char *guid, *resources;
static int messages;
static char last_message[512];

static void logger(void *env, const char *instance, fmi2Status status, const char *category,
                   const char *format, ...) {
    va_list args;
    (void)env, (void)instance, (void)status, (void)category;
    va_start(args, format);
    vsnprintf(last_message, sizeof last_message, format, args);
    va_end(args);
    messages++;
}

static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

static void *load(const char *path) {
#ifdef _WIN32
    return (void *)LoadLibraryA(path);
#else
    return dlopen(path, RTLD_NOW | RTLD_LOCAL);
#endif
}

static void *symbol(void *library, const char *name) {
#ifdef _WIN32
    void *f = (void *)GetProcAddress((HMODULE)library, name);
#else
    void *f = dlsym(library, name);
#endif
    if (!f) {
        fprintf(stderr, "missing symbol %s\n", name);
        exit(2);
    }
    return f;
}

/* The bits of a double, so that output compares exactly. */
static unsigned long long bits(double v) {
    uint64_t u;
    memcpy(&u, &v, sizeof u);
    return (unsigned long long)u;
}

static fmi2Component initialized(const char *name, double x, double x_dot, double theta) {
    const fmi2ValueReference vr[3] = {18, 19, 20}; /* x, x_dot, theta */
    const fmi2Real start[3] = {x, x_dot, theta};
    fmi2Component c = api.instantiate(name, fmi2CoSimulation, guid, resources, &callbacks, 0, 0);
    if (!c || api.set_real(c, vr, 3, start) != 0 || api.setup(c, 0, 0.0, 0.0, 0, 0.0) != 0 ||
        api.enter_init(c) != 0 || api.exit_init(c) != 0) {
        fprintf(stderr, "cannot initialize %s: %s\n", name, last_message);
        exit(2);
    }
    return c;
}

/* Runs from 0 with step 0.01 until stop or the first non-OK status; prints the end state. */
static void run(const char *label, double x, double x_dot, double theta, int steps) {
    const fmi2ValueReference state[4] = {18, 19, 20, 21};
    fmi2Real w[4];
    fmi2Component c = initialized(label, x, x_dot, theta);
    fmi2Status status = 0;
    int i;
    for (i = 0; i < steps && status == 0; i++)
        status = api.do_step(c, i * 0.01, 0.01, 1);
    if (status == 0) {
        api.get_real(c, state, 4, w);
        printf("%s status=%d steps=%d x=%llx x_dot=%llx theta=%llx theta_dot=%llx\n", label,
               status, i, bits(w[0]), bits(w[1]), bits(w[2]), bits(w[3]));
    } else {
        fmi2Boolean terminated = 0;
        fmi2Real last = -1.0;
        api.get_boolean_status(c, fmi2Terminated, &terminated);
        api.get_real_status(c, fmi2LastSuccessfulTime, &last);
        printf("%s status=%d steps=%d terminated=%d last_successful_time=%llx (%.6g)\n", label,
               status, i, terminated, bits(last), last);
    }
    api.terminate(c);
    api.free_instance(c);
}

/* A sweep of start angles over the whole circle, 10 s each: balanced or fallen (fmi2Discard),
 * through every range of sin and cos the motion reaches. */
static void sweep(void) {
    char label[32];
    int k;
    for (k = 0; k <= 24; k++) {
        snprintf(label, sizeof label, "sweep%02d", k);
        run(label, 0.5, -0.3, -3.1 + k * (6.2 / 24), 1000);
    }
}

/* Calls no well-behaved importer makes; each must answer with a status, not a crash. */
static void hostile(void) {
    const fmi2ValueReference unknown = 99999, x = 18, force = 16;
    fmi2Real v = 0.0, nan_value = NAN;
    fmi2FMUstate state = NULL;
    char garbage[64];
    fmi2Component c;

    memset(garbage, 0x5a, sizeof garbage);
    printf("hostile null_component_do_step=%d\n", api.do_step(NULL, 0.0, 0.01, 1));
    printf("hostile null_component_get_real=%d\n", api.get_real(NULL, &x, 1, &v));
    printf("hostile null_guid_instantiate=%s\n",
           api.instantiate("n", fmi2CoSimulation, NULL, resources, &callbacks, 0, 0) ? "instance"
                                                                                   : "NULL");

    c = api.instantiate("order", fmi2CoSimulation, guid, resources, &callbacks, 0, 0);
    printf("hostile do_step_before_initialization=%d\n", api.do_step(c, 0.0, 0.01, 1));
    api.free_instance(c);

    c = initialized("arrays", -2.0, 2.0, 1.0);
    printf("hostile null_value_reference_array=%d\n", api.get_real(c, NULL, 1, &v));
    printf("hostile null_value_array=%d\n", api.get_real(c, &x, 1, NULL));
    api.free_instance(c);

    c = initialized("unknown", -2.0, 2.0, 1.0);
    printf("hostile unknown_value_reference=%d\n", api.get_real(c, &unknown, 1, &v));
    api.free_instance(c);

    c = initialized("nan", -2.0, 2.0, 1.0);
    printf("hostile nan_input=%d\n", api.set_real(c, &force, 1, &nan_value));
    api.free_instance(c);

    c = initialized("state", -2.0, 2.0, 1.0);
    printf("hostile corrupt_fmu_state=%d\n", api.deserialize(c, garbage, sizeof garbage, &state));
    api.free_instance(c);
    printf("hostile messages_logged=%s\n", messages > 0 ? "yes" : "no");
}

/* A panic inside the FMU's guard: answered with a status and a log message, not a crash; the
 * instance then refuses further calls. */
static void panic_caught(void *library) {
    Simple probe = (Simple)symbol(library, "pendulumTestPanic");
    fmi2Component c = initialized("panic", -2.0, 2.0, 1.0);
    fmi2Status status;
    messages = 0;
    status = probe(c);
    printf("panic status=%d logged=%s", status,
           messages > 0 && strstr(last_message, "pendulumTestPanic") ? "yes" : "no");
    printf(" do_step_after=%d\n", api.do_step(c, 0.0, 0.01, 1));
    api.free_instance(c);
}

static void logger3(void *env, fmi3Status status, const char *category, const char *message) {
    (void)env, (void)status, (void)category;
    snprintf(last_message, sizeof last_message, "%s", message);
    messages++;
}

/* panic_caught through FMI 3.0: an FMI 3.0 Co-Simulation instance in Step Mode, its guard. */
static void panic3_caught(void *library) {
    Instantiate3 instantiate = (Instantiate3)symbol(library, "fmi3InstantiateCoSimulation");
    EnterInitialization3 enter_init =
        (EnterInitialization3)symbol(library, "fmi3EnterInitializationMode");
    Simple3 exit_init = (Simple3)symbol(library, "fmi3ExitInitializationMode");
    Simple3 probe = (Simple3)symbol(library, "pendulumTestPanic3");
    DoStep3 do_step = (DoStep3)symbol(library, "fmi3DoStep");
    FreeInstance3 free_instance = (FreeInstance3)symbol(library, "fmi3FreeInstance");
    bool event, terminate, early;
    double last;
    fmi3Status status;
    fmi3Instance c = instantiate("panic3", guid, NULL, false, false, false, false, NULL, 0, NULL,
                                 logger3, NULL);
    if (!c || enter_init(c, false, 0.0, 0.0, false, 0.0) != 0 || exit_init(c) != 0) {
        fprintf(stderr, "cannot initialize panic3: %s\n", last_message);
        exit(2);
    }
    messages = 0;
    status = probe(c);
    printf("panic3 status=%d logged=%s", status,
           messages > 0 && strstr(last_message, "pendulumTestPanic3") ? "yes" : "no");
    printf(" do_step_after=%d\n", do_step(c, 0.0, 0.01, true, &event, &terminate, &early, &last));
    free_instance(c);
}

int main(int argc, char **argv) {
    void *library;
    if (argc != 4 &&
        !(argc == 5 && (strcmp(argv[4], "--panic") == 0 || strcmp(argv[4], "--panic3") == 0))) {
        fprintf(stderr, "usage: %s LIBRARY GUID RESOURCE_URI [--panic | --panic3]\n", argv[0]);
        return 2;
    }
    guid = argv[2];
    resources = argv[3];
    library = load(argv[1]);
    if (!library) {
        fprintf(stderr, "cannot load %s\n", argv[1]);
        return 2;
    }
    api.instantiate = (Instantiate)symbol(library, "fmi2Instantiate");
    api.free_instance = (FreeInstance)symbol(library, "fmi2FreeInstance");
    api.setup = (SetupExperiment)symbol(library, "fmi2SetupExperiment");
    api.enter_init = (Simple)symbol(library, "fmi2EnterInitializationMode");
    api.exit_init = (Simple)symbol(library, "fmi2ExitInitializationMode");
    api.terminate = (Simple)symbol(library, "fmi2Terminate");
    api.get_real = (Reals)symbol(library, "fmi2GetReal");
    api.set_real = (SetReals)symbol(library, "fmi2SetReal");
    api.do_step = (DoStep)symbol(library, "fmi2DoStep");
    api.get_real_status = (RealStatus)symbol(library, "fmi2GetRealStatus");
    api.get_boolean_status = (BooleanStatus)symbol(library, "fmi2GetBooleanStatus");
    api.deserialize = (DeSerialize)symbol(library, "fmi2DeSerializeFMUstate");

    if (argc == 5 && strcmp(argv[4], "--panic3") == 0) {
        panic3_caught(library);
        return 0;
    }
    if (argc == 5) {
        panic_caught(library);
        return 0;
    }
    run("example4", -2.0, 2.0, 1.0, 1000);
    run("figure8", 0.0, 0.0, 1.5, 1000);
    sweep();
    hostile();
    return 0;
}
