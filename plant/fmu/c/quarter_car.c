/* rigloop's example FMUs: the thesis quarter car (cubic suspension and tyre springs) and, built
 * with -DRIGLOOP_NONSMOOTH, the non-smooth quarter car of the `quarter-car-ns` preset
 * (asymmetric damper, compression bump stop, optional rebound stop, tyre that lifts off).
 * One source for both FMI 2.0 interfaces: Model Exchange (the importer integrates the
 * derivatives) and Co-Simulation (fmi2DoStep integrates one classic RK4 step with the input
 * ramped linearly over the step, as rigloop's own kernels do).
 *
 * Coordinates q = [z (sprung), zu (unsprung)], state x = [z, zu, vz, vzu]; one force input f
 * acting downwards on the unsprung mass (b = [0, -1]); outputs z and zu in metres. The sums are
 * written term for term as rigloop's general and non-smooth kernels write them, so the Model
 * Exchange derivatives give the same numbers as the built-in preset.
 *
 * Two parameters exist for rigloop's tests only: fail_time (>= 0: every call at or after that
 * time returns fmi2Error with a message) and crash_time (>= 0: the process aborts at that
 * time). Both default to -1 (off).
 *
 * Built with -DRIGLOOP_FMI3 the same model exports the FMI 3.0 API instead (fmi3...: Model
 * Exchange and Co-Simulation; FMI 3.0 has no input derivatives, so fmi3DoStep holds the input
 * over the step).
 *
 * The FMI 2.0 types are declared here (the standard's fmi2TypesPlatform.h and
 * fmi2FunctionTypes.h), and the few FMI 3.0 ones the 3.0 build needs, so the build needs no
 * headers. */
#include <stdarg.h>
#include <stdbool.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;

#define fmi2True 1
#define fmi2False 0

typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;

typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
typedef void *(*fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void (*fmi2CallbackFreeMemory)(void *);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);

typedef struct {
    const fmi2CallbackLogger logger;
    const fmi2CallbackAllocateMemory allocateMemory;
    const fmi2CallbackFreeMemory freeMemory;
    const fmi2StepFinished stepFinished;
    const fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

typedef struct {
    fmi2Boolean newDiscreteStatesNeeded;
    fmi2Boolean terminateSimulation;
    fmi2Boolean nominalsOfContinuousStatesChanged;
    fmi2Boolean valuesOfContinuousStatesChanged;
    fmi2Boolean nextEventTimeDefined;
    fmi2Real nextEventTime;
} fmi2EventInfo;

/* FMI 3.0 (fmi3PlatformTypes.h, fmi3FunctionTypes.h): the instance is this file's Model. */
typedef void (*fmi3LogMessageCallback)(void *env, int status, const char *category, const char *message);
#define FMI3_ERROR 3

#define EXPORT __attribute__((visibility("default")))

/* Value references: the order of modelDescription.xml (rigloop-fmu's example.rs writes it). */
enum {
    VR_F = 0,
    VR_Z,
    VR_ZU,
    VR_VZ,
    VR_VZU,
    VR_DER_Z,
    VR_DER_ZU,
    VR_DER_VZ,
    VR_DER_VZU,
    VR_FAIL_TIME,
    VR_CRASH_TIME,
#ifndef RIGLOOP_NONSMOOTH
    VR_M, VR_MU, VR_KS, VR_CS, VR_KS_3, VR_KT, VR_KT_3,
#else
    VR_M, VR_MU, VR_KS, VR_KS_3, VR_CS_C, VR_CS_R, VR_KB, VR_GB, VR_KR, VR_GR, VR_KT, VR_CT, VR_G,
#endif
    VR_COUNT
};

#define N_STATES 4
#define FIRST_PARAM VR_FAIL_TIME

typedef struct {
    fmi2Real p[VR_COUNT]; /* parameters, by value reference (other slots unused) */
    fmi2Real x[N_STATES];
    fmi2Real u;  /* the input force */
    fmi2Real du; /* its time derivative (Co-Simulation input interpolation) */
    fmi2Real time;
    fmi2Type type;
    int initialised;
    fmi2CallbackLogger logger;     /* FMI 2.0 */
    fmi3LogMessageCallback log3;   /* FMI 3.0 */
    fmi2ComponentEnvironment env;
    char name[64];
} Model;

static void defaults(Model *m) {
    memset(m->p, 0, sizeof m->p);
    m->p[VR_FAIL_TIME] = -1.0;
    m->p[VR_CRASH_TIME] = -1.0;
#ifndef RIGLOOP_NONSMOOTH
    m->p[VR_M] = 240.0;
    m->p[VR_MU] = 36.0;
    m->p[VR_KS] = 42000.0;
    m->p[VR_CS] = 980.0;
    m->p[VR_KS_3] = 0.0;
    m->p[VR_KT] = 320000.0;
    m->p[VR_KT_3] = 0.0;
#else
    m->p[VR_M] = 240.0;
    m->p[VR_MU] = 36.0;
    m->p[VR_KS] = 42000.0;
    m->p[VR_KS_3] = 0.0;
    m->p[VR_CS_C] = 600.0;
    m->p[VR_CS_R] = 1400.0;
    m->p[VR_KB] = 420000.0;
    m->p[VR_GB] = 0.015;
    m->p[VR_KR] = 0.0;
    m->p[VR_GR] = 0.05;
    m->p[VR_KT] = 320000.0;
    m->p[VR_CT] = 0.0;
    m->p[VR_G] = 9.81;
#endif
    memset(m->x, 0, sizeof m->x);
    m->u = 0.0;
    m->du = 0.0;
    m->time = 0.0;
    m->initialised = 0;
}

/* An error message to whichever logger the instance has. */
static void report(Model *m, const char *format, ...) {
    char text[512];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    if (m->logger) m->logger(m->env, m->name, fmi2Error, "logStatusError", "%s", text);
    if (m->log3) m->log3(m->env, FMI3_ERROR, "logStatusError", text);
}

/* The test hooks: an error status from fail_time on, an abort at crash_time. */
static fmi2Status hooks(Model *m, fmi2Real t) {
    if (m->p[VR_CRASH_TIME] >= 0.0 && t >= m->p[VR_CRASH_TIME]) {
        abort();
    }
    if (m->p[VR_FAIL_TIME] >= 0.0 && t >= m->p[VR_FAIL_TIME]) {
        report(m, "injected failure at t = %g s (parameter fail_time = %g)", t, m->p[VR_FAIL_TIME]);
        return fmi2Error;
    }
    return fmi2OK;
}

#ifdef RIGLOOP_NONSMOOTH
static double damper(double dv, double cc, double cr) { return dv > 0.0 ? cr * dv : cc * dv; }
static double bump(double d, double k, double gc, double gr) {
    if (d < -gc) return k * (d + gc);
    if (d > gr) return k * (d - gr);
    return 0.0;
}
static double contact(double d, double dv, double k, double c, double preload) {
    if (k * d >= preload) return preload;
    double f = k * d + c * dv;
    return f < preload ? f : preload;
}
#endif

/* Accelerations [az, azu] at state x under force u, as the built-in kernels sum them. */
static void accel(const Model *m, const double *x, double u, double *a) {
    const double *p = m->p;
    double z = x[0], zu = x[1], vz = x[2], vzu = x[3];
    double f0 = 0.0 * u, f1 = 0.0 + -1.0 * u;
    double d = 0.0, dv = 0.0, fe;
    d += 1.0 * z;
    d += -1.0 * zu;
    dv += 1.0 * vz;
    dv += -1.0 * vzu;
#ifndef RIGLOOP_NONSMOOTH
    fe = p[VR_KS] * d + p[VR_KS_3] * d * d * d + p[VR_CS] * dv;
    f0 -= 1.0 * fe;
    f1 -= -1.0 * fe;
    fe = p[VR_KT] * zu + p[VR_KT_3] * zu * zu * zu + 0.0 * vzu;
    f1 -= 1.0 * fe;
#else
    fe = p[VR_KS] * d + p[VR_KS_3] * d * d * d + 0.0 * dv;
    f0 -= 1.0 * fe;
    f1 -= -1.0 * fe;
    fe = damper(dv, p[VR_CS_C], p[VR_CS_R]);
    if (fe != 0.0) { f0 -= 1.0 * fe; f1 -= -1.0 * fe; }
    fe = bump(d, p[VR_KB], p[VR_GB], INFINITY);
    if (fe != 0.0) { f0 -= 1.0 * fe; f1 -= -1.0 * fe; }
    if (p[VR_KR] > 0.0) {
        fe = bump(d, p[VR_KR], INFINITY, p[VR_GR]);
        if (fe != 0.0) { f0 -= 1.0 * fe; f1 -= -1.0 * fe; }
    }
    fe = contact(zu, vzu, p[VR_KT], p[VR_CT], (p[VR_M] + p[VR_MU]) * p[VR_G]);
    if (fe != 0.0) { f1 -= 1.0 * fe; }
#endif
    a[0] = f0 * (1.0 / p[VR_M]);
    a[1] = f1 * (1.0 / p[VR_MU]);
}

/* dx/dt = [vz, vzu, az, azu]. */
static void derivatives(const Model *m, const double *x, double u, double *dx) {
    double a[2];
    accel(m, x, u, a);
    dx[0] = x[2];
    dx[1] = x[3];
    dx[2] = a[0];
    dx[3] = a[1];
}

/* One classic RK4 step of h with the input ramped from u to u + du h (rigloop's own scheme). */
static void rk4(Model *m, double h) {
    double u0 = m->u, u1 = m->u + m->du * h, um = 0.5 * (u0 + u1);
    double k1[N_STATES], k2[N_STATES], k3[N_STATES], k4[N_STATES], y[N_STATES];
    double *x = m->x;
    derivatives(m, x, u0, k1);
    for (int i = 0; i < N_STATES; i++) y[i] = x[i] + 0.5 * h * k1[i];
    derivatives(m, y, um, k2);
    for (int i = 0; i < N_STATES; i++) y[i] = x[i] + 0.5 * h * k2[i];
    derivatives(m, y, um, k3);
    for (int i = 0; i < N_STATES; i++) y[i] = x[i] + h * k3[i];
    derivatives(m, y, u1, k4);
    double h6 = h / 6.0;
    for (int i = 0; i < N_STATES; i++) x[i] = x[i] + h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    m->u = u1;
}

/* The value reference of the independent variable `time` (FMI 3.0 requires one). */
#define VR_TIME 1000

static fmi2Status get(Model *m, fmi2ValueReference vr, fmi2Real *value) {
    double dx[N_STATES];
    switch (vr) {
    case VR_TIME: *value = m->time; return fmi2OK;
    case VR_F: *value = m->u; return fmi2OK;
    case VR_Z: case VR_ZU: case VR_VZ: case VR_VZU: *value = m->x[vr - VR_Z]; return fmi2OK;
    case VR_DER_Z: case VR_DER_ZU: case VR_DER_VZ: case VR_DER_VZU:
        derivatives(m, m->x, m->u, dx);
        *value = dx[vr - VR_DER_Z];
        return fmi2OK;
    default:
        if (vr >= FIRST_PARAM && vr < VR_COUNT) { *value = m->p[vr]; return fmi2OK; }
        return fmi2Error;
    }
}

static fmi2Status set(Model *m, fmi2ValueReference vr, fmi2Real value) {
    if (vr == VR_F) {
        m->u = value;
    } else if (vr >= FIRST_PARAM && vr < VR_COUNT) {
        if (m->initialised) {
            report(m, "parameters are fixed after initialisation");
            return fmi2Error;
        }
        m->p[vr] = value;
    } else {
        return fmi2Error;
    }
    return fmi2OK;
}

static fmi2Status exit_initialization(Model *m) {
    if (m->p[VR_M] <= 0.0 || m->p[VR_MU] <= 0.0) {
        report(m, "the masses M and mu must be positive");
        return fmi2Error;
    }
    m->initialised = 1;
    return fmi2OK;
}

#ifndef RIGLOOP_FMI3

/* ---- common functions ---- */

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    (void)c; (void)on; (void)n; (void)cat;
    return fmi2OK;
}

EXPORT fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                                     const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                     fmi2Boolean logging) {
    (void)guid; (void)location; (void)visible; (void)logging;
    Model *m = (Model *)calloc(1, sizeof(Model));
    if (m == NULL) return NULL;
    defaults(m);
    m->type = type;
    m->logger = functions ? functions->logger : NULL;
    m->env = functions ? functions->componentEnvironment : NULL;
    snprintf(m->name, sizeof m->name, "%s", name ? name : "instance");
    return m;
}

EXPORT void fmi2FreeInstance(fmi2Component c) { free(c); }

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol, fmi2Real start,
                                      fmi2Boolean stopDefined, fmi2Real stop) {
    (void)tolDefined; (void)tol; (void)stopDefined; (void)stop;
    ((Model *)c)->time = start;
    return fmi2OK;
}

EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) { return exit_initialization((Model *)c); }
EXPORT fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
EXPORT fmi2Status fmi2Reset(fmi2Component c) {
    defaults((Model *)c);
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    Model *m = (Model *)c;
    for (size_t i = 0; i < n; i++) {
        if (get(m, vr[i], &value[i]) != fmi2OK) return fmi2Error;
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    Model *m = (Model *)c;
    for (size_t i = 0; i < n; i++) {
        if (set(m, vr[i], value[i]) != fmi2OK) return fmi2Error;
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    (void)c; (void)vr; (void)v; return n == 0 ? fmi2OK : fmi2Error;
}
EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    (void)c; (void)vr; (void)v; return n == 0 ? fmi2OK : fmi2Error;
}
EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    (void)c; (void)vr; (void)v; return n == 0 ? fmi2OK : fmi2Error;
}
EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    (void)c; (void)vr; (void)v; return n == 0 ? fmi2OK : fmi2Error;
}
EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    (void)c; (void)vr; (void)v; return n == 0 ? fmi2OK : fmi2Error;
}
EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    (void)c; (void)vr; (void)v; return n == 0 ? fmi2OK : fmi2Error;
}

/* No FMU state saving: canGetAndSetFMUstate is false in modelDescription.xml. */
EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)c; (void)s; return fmi2Error; }
EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)c; (void)s; (void)n; return fmi2Error;
}
EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    (void)c; (void)s; (void)b; (void)n; return fmi2Error;
}
EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) {
    (void)c; (void)s; (void)b; (void)n; return fmi2Error;
}
EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                               const fmi2ValueReference z[], size_t nz, const fmi2Real dv[],
                                               fmi2Real dz[]) {
    (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz; return fmi2Error;
}

/* ---- Model Exchange ---- */

EXPORT fmi2Status fmi2EnterEventMode(fmi2Component c) { (void)c; return fmi2OK; }
EXPORT fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    (void)c;
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    return fmi2OK;
}
EXPORT fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { (void)c; return fmi2OK; }
EXPORT fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSet, fmi2Boolean *enterEvent,
                                              fmi2Boolean *terminate) {
    (void)noSet;
    *enterEvent = fmi2False;
    *terminate = fmi2False;
    return hooks((Model *)c, ((Model *)c)->time);
}
EXPORT fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) {
    ((Model *)c)->time = t;
    return fmi2OK;
}
EXPORT fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t n) {
    if (n != N_STATES) return fmi2Error;
    memcpy(((Model *)c)->x, x, sizeof(double) * N_STATES);
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t n) {
    Model *m = (Model *)c;
    if (n != N_STATES) return fmi2Error;
    fmi2Status s = hooks(m, m->time);
    if (s != fmi2OK) return s;
    derivatives(m, m->x, m->u, dx);
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real e[], size_t n) {
    (void)c; (void)e; return n == 0 ? fmi2OK : fmi2Error;
}
EXPORT fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t n) {
    if (n != N_STATES) return fmi2Error;
    memcpy(x, ((Model *)c)->x, sizeof(double) * N_STATES);
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t n) {
    (void)c;
    for (size_t i = 0; i < n; i++) x[i] = 1.0;
    return fmi2OK;
}

/* ---- Co-Simulation ---- */

EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                              const fmi2Integer order[], const fmi2Real value[]) {
    Model *m = (Model *)c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != VR_F || order[i] != 1) return fmi2Error;
        m->du = value[i];
    }
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                               const fmi2Integer order[], fmi2Real value[]) {
    (void)c; (void)vr; (void)order; (void)value; return n == 0 ? fmi2OK : fmi2Error;
}

/* One classic RK4 step of h with the input ramped from u to u + du h (rigloop's own scheme). */
EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    (void)noSetPrior;
    Model *m = (Model *)c;
    fmi2Status s = hooks(m, t);
    if (s != fmi2OK) return s;
    rk4(m, h);
    m->time = t + h;
    return fmi2OK;
}
EXPORT fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) {
    (void)c; (void)k; (void)v; return fmi2Discard;
}
EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    (void)c; (void)k; (void)v; return fmi2Discard;
}
EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) {
    (void)c; (void)k; (void)v; return fmi2Discard;
}
EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    (void)c; (void)k; (void)v; return fmi2Discard;
}
EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) {
    (void)c; (void)k; (void)v; return fmi2Discard;
}

#else /* RIGLOOP_FMI3 */

/* ---- FMI 3.0: common functions ---- */

static Model *instantiate3(const char *name, void *env, fmi3LogMessageCallback log, fmi2Type type) {
    Model *m = (Model *)calloc(1, sizeof(Model));
    if (m == NULL) return NULL;
    defaults(m);
    m->type = type;
    m->log3 = log;
    m->env = env;
    snprintf(m->name, sizeof m->name, "%s", name ? name : "instance");
    return m;
}

EXPORT const char *fmi3GetVersion(void) { return "3.0"; }
EXPORT int fmi3SetDebugLogging(void *c, bool on, size_t n, const char *const cat[]) {
    (void)c; (void)on; (void)n; (void)cat;
    return fmi2OK;
}
EXPORT void *fmi3InstantiateModelExchange(const char *name, const char *token, const char *resources, bool visible,
                                          bool logging, void *env, fmi3LogMessageCallback log) {
    (void)token; (void)resources; (void)visible; (void)logging;
    return instantiate3(name, env, log, fmi2ModelExchange);
}
EXPORT void *fmi3InstantiateCoSimulation(const char *name, const char *token, const char *resources, bool visible,
                                         bool logging, bool eventModeUsed, bool earlyReturnAllowed,
                                         const unsigned int required[], size_t nRequired, void *env,
                                         fmi3LogMessageCallback log, void *intermediateUpdate) {
    (void)token; (void)resources; (void)visible; (void)logging; (void)earlyReturnAllowed; (void)required;
    (void)nRequired; (void)intermediateUpdate;
    if (eventModeUsed) {
        if (log) log(env, FMI3_ERROR, "logStatusError", "event mode is not supported (hasEventMode = false)");
        return NULL;
    }
    return instantiate3(name, env, log, fmi2CoSimulation);
}
EXPORT void *fmi3InstantiateScheduledExecution(void) { return NULL; }
EXPORT void fmi3FreeInstance(void *c) { free(c); }
EXPORT int fmi3EnterInitializationMode(void *c, bool tolDefined, double tol, double start, bool stopDefined,
                                       double stop) {
    (void)tolDefined; (void)tol; (void)stopDefined; (void)stop;
    ((Model *)c)->time = start;
    return fmi2OK;
}
EXPORT int fmi3ExitInitializationMode(void *c) { return exit_initialization((Model *)c); }
EXPORT int fmi3EnterEventMode(void *c) { (void)c; return fmi2OK; }
EXPORT int fmi3Terminate(void *c) { (void)c; return fmi2OK; }
EXPORT int fmi3Reset(void *c) {
    defaults((Model *)c);
    return fmi2OK;
}
EXPORT int fmi3GetFloat64(void *c, const unsigned int vr[], size_t nvr, double values[], size_t nValues) {
    Model *m = (Model *)c;
    if (nValues != nvr) return fmi2Error;
    for (size_t i = 0; i < nvr; i++) {
        if (get(m, vr[i], &values[i]) != fmi2OK) return fmi2Error;
    }
    return fmi2OK;
}
EXPORT int fmi3SetFloat64(void *c, const unsigned int vr[], size_t nvr, const double values[], size_t nValues) {
    Model *m = (Model *)c;
    if (nValues != nvr) return fmi2Error;
    for (size_t i = 0; i < nvr; i++) {
        if (set(m, vr[i], values[i]) != fmi2OK) return fmi2Error;
    }
    return fmi2OK;
}
EXPORT int fmi3UpdateDiscreteStates(void *c, bool *needUpdate, bool *terminate, bool *nominalsChanged,
                                    bool *valuesChanged, bool *nextDefined, double *next) {
    (void)c;
    *needUpdate = false;
    *terminate = false;
    *nominalsChanged = false;
    *valuesChanged = false;
    *nextDefined = false;
    *next = 0.0;
    return fmi2OK;
}

/* ---- FMI 3.0: Model Exchange ---- */

EXPORT int fmi3EnterContinuousTimeMode(void *c) { (void)c; return fmi2OK; }
EXPORT int fmi3CompletedIntegratorStep(void *c, bool noSetPrior, bool *enterEvent, bool *terminate) {
    (void)noSetPrior;
    *enterEvent = false;
    *terminate = false;
    return hooks((Model *)c, ((Model *)c)->time);
}
EXPORT int fmi3SetTime(void *c, double t) {
    ((Model *)c)->time = t;
    return fmi2OK;
}
EXPORT int fmi3SetContinuousStates(void *c, const double x[], size_t n) {
    if (n != N_STATES) return fmi2Error;
    memcpy(((Model *)c)->x, x, sizeof(double) * N_STATES);
    return fmi2OK;
}
EXPORT int fmi3GetContinuousStateDerivatives(void *c, double dx[], size_t n) {
    Model *m = (Model *)c;
    if (n != N_STATES) return fmi2Error;
    fmi2Status s = hooks(m, m->time);
    if (s != fmi2OK) return s;
    derivatives(m, m->x, m->u, dx);
    return fmi2OK;
}
EXPORT int fmi3GetEventIndicators(void *c, double e[], size_t n) {
    (void)c; (void)e; return n == 0 ? fmi2OK : fmi2Error;
}
EXPORT int fmi3GetContinuousStates(void *c, double x[], size_t n) {
    if (n != N_STATES) return fmi2Error;
    memcpy(x, ((Model *)c)->x, sizeof(double) * N_STATES);
    return fmi2OK;
}
EXPORT int fmi3GetNominalsOfContinuousStates(void *c, double x[], size_t n) {
    (void)c;
    for (size_t i = 0; i < n; i++) x[i] = 1.0;
    return fmi2OK;
}
EXPORT int fmi3GetNumberOfEventIndicators(void *c, size_t *n) { (void)c; *n = 0; return fmi2OK; }
EXPORT int fmi3GetNumberOfContinuousStates(void *c, size_t *n) { (void)c; *n = N_STATES; return fmi2OK; }

/* ---- FMI 3.0: Co-Simulation ---- */

EXPORT int fmi3EnterStepMode(void *c) { (void)c; return fmi2OK; }
/* One classic RK4 step of h with the input held (FMI 3.0 has no input derivatives). */
EXPORT int fmi3DoStep(void *c, double t, double h, bool noSetPrior, bool *eventHandlingNeeded, bool *terminate,
                      bool *earlyReturn, double *lastSuccessfulTime) {
    (void)noSetPrior;
    Model *m = (Model *)c;
    *eventHandlingNeeded = false;
    *terminate = false;
    *earlyReturn = false;
    *lastSuccessfulTime = t;
    fmi2Status s = hooks(m, t);
    if (s != fmi2OK) return s;
    m->du = 0.0;
    rk4(m, h);
    m->time = t + h;
    *lastSuccessfulTime = m->time;
    return fmi2OK;
}

#endif /* RIGLOOP_FMI3 */
