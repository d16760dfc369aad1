/* C test harness for the ancf-shell FMU, written like an importer: it dlopen()s
 * binaries/linux64/<id>.so from an unpacked FMU, resolves all 34 FMI 2.0 Co-Simulation symbols
 * through the official function types of fmi2Functions.h, and drives the call patterns of
 * fmpy, fmusim and the FMU Compliance Checker.
 *
 *   harness UNPACKED_FMU_DIR MODEL_IDENTIFIER GOLDEN_FILE
 *
 * GOLDEN_FILE is Chrono's UT_ANCFShellIso.txt (t, tip z); the FMU must be the Iso plate.
 * Prints "N passed, M failed" and exits non-zero on any failure. Meant to run clean under
 * valgrind (memcheck). */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "model_description.h"

static int passed = 0, failed = 0;
#define CHECK(cond, ...)                                   \
    do {                                                   \
        if (cond) {                                        \
            passed++;                                      \
        } else {                                           \
            failed++;                                      \
            printf("FAIL %s:%d: ", __FILE__, __LINE__);    \
            printf(__VA_ARGS__);                           \
            printf("\n");                                  \
        }                                                  \
    } while (0)

/* ------------------------------------------------------------------ the FMI functions */
#define FMI_FUNCS(X)                                                                              \
    X(fmi2GetTypesPlatform) X(fmi2GetVersion) X(fmi2SetDebugLogging) X(fmi2Instantiate)            \
    X(fmi2FreeInstance) X(fmi2SetupExperiment) X(fmi2EnterInitializationMode)                       \
    X(fmi2ExitInitializationMode) X(fmi2Terminate) X(fmi2Reset) X(fmi2GetReal) X(fmi2GetInteger)    \
    X(fmi2GetBoolean) X(fmi2GetString) X(fmi2SetReal) X(fmi2SetInteger) X(fmi2SetBoolean)           \
    X(fmi2SetString) X(fmi2GetFMUstate) X(fmi2SetFMUstate) X(fmi2FreeFMUstate)                     \
    X(fmi2SerializedFMUstateSize) X(fmi2SerializeFMUstate) X(fmi2DeSerializeFMUstate)              \
    X(fmi2GetDirectionalDerivative) X(fmi2SetRealInputDerivatives) X(fmi2GetRealOutputDerivatives) \
    X(fmi2DoStep) X(fmi2CancelStep) X(fmi2GetStatus) X(fmi2GetRealStatus) X(fmi2GetIntegerStatus)  \
    X(fmi2GetBooleanStatus) X(fmi2GetStringStatus)

typedef struct {
#define FIELD(name) name##TYPE *name;
    FMI_FUNCS(FIELD)
#undef FIELD
} Fmi;

static void *lib = NULL;

static int load(Fmi *f, const char *path) {
    lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        printf("dlopen %s: %s\n", path, dlerror());
        return 0;
    }
    int n = 0;
#define RESOLVE(name)                                      \
    f->name = (name##TYPE *)dlsym(lib, #name);             \
    if (f->name) n++; else printf("missing symbol %s\n", #name);
    FMI_FUNCS(RESOLVE)
#undef RESOLVE
    return n;
}

/* ------------------------------------------------------------------ loggers */
static int env_marker; /* its address is our componentEnvironment */
static int log_calls = 0, log_bad_env = 0, log_bad_category = 0, log_bad_name = 0, log_unescaped = 0;
static char last_msg[4096];
static char expected_name[256];
static const char *given_name_ptr = NULL;
static const char *categories[] = {"logEvents", "logStatusWarning", "logStatusDiscard", "logStatusError",
                                   "logStatusFatal", "logAll", "logSolver", "logFmiCalls"};

static void check_common(fmi2ComponentEnvironment env, fmi2String name, fmi2String category) {
    log_calls++;
    if (env != (void *)&env_marker) log_bad_env++;
    int ok = 0;
    for (size_t i = 0; category && i < sizeof categories / sizeof *categories; i++)
        if (strcmp(category, categories[i]) == 0) ok = 1;
    if (!ok) log_bad_category++;
    /* the FMU must have copied the instance name: content equal, pointer different */
    if (!name || (expected_name[0] && strcmp(name, expected_name) != 0) || name == given_name_ptr) log_bad_name++;
}

/* A formatting logger, as fmpy's and fmusim's proxies are. */
static void logger_formatting(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                              fmi2String category, fmi2String message, ...) {
    (void)status;
    check_common(env, name, category);
    va_list ap;
    va_start(ap, message);
    vsnprintf(last_msg, sizeof last_msg, message, ap);
    va_end(ap);
    if (getenv("HARNESS_VERBOSE")) printf("  [%s] %s\n", category ? category : "-", last_msg);
}

/* A non-formatting logger: the raw message must have every '%' doubled. */
static void logger_raw(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                       fmi2String message, ...) {
    (void)status;
    check_common(env, name, category);
    for (const char *p = message; *p; p++) {
        if (*p == '%') {
            if (p[1] == '%') p++;
            else log_unescaped++;
        }
    }
    snprintf(last_msg, sizeof last_msg, "%s", message);
}

/* ------------------------------------------------------------------ helpers */
static Fmi F;
static char guid[128];
static char res_slash[4096], res_plain[4096], res_short[4096];

static fmi2Component make(const char *name, const char *res, fmi2CallbackLogger logger, int loggingOn) {
    /* a stack-allocated callback struct, gone after the call (as in fmusim) */
    fmi2CallbackFunctions cb = {logger, NULL, NULL, NULL, &env_marker};
    snprintf(expected_name, sizeof expected_name, "%s", name);
    given_name_ptr = name;
    return F.fmi2Instantiate(name, fmi2CoSimulation, guid, res, &cb, fmi2False, loggingOn);
}

static int init(fmi2Component c, double stop) {
    if (F.fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, stop > 0, stop) != fmi2OK) return 0;
    if (F.fmi2EnterInitializationMode(c) != fmi2OK) return 0;
    return F.fmi2ExitInitializationMode(c) == fmi2OK;
}

/* runs steps k0 .. k0+n-1 of the grid k*h (as fmpy does: tc = k h, step = (k+1) h - tc), storing tip z */
static int run(fmi2Component c, int k0, double h, int n, fmi2ValueReference vz, double *z) {
    for (int k = 0; k < n; k++) {
        double tc = (k0 + k) * h;
        if (F.fmi2DoStep(c, tc, (k0 + k + 1) * h - tc, fmi2True) != fmi2OK) return 0;
        if (F.fmi2GetReal(c, &vz, 1, &z[k]) != fmi2OK) return 0;
    }
    return 1;
}

int main(int argc, char **argv) {
    if (argc < 4) {
        printf("usage: %s UNPACKED_FMU_DIR MODEL_IDENTIFIER GOLDEN_FILE [TEST_PANIC_LIBRARY]\n", argv[0]);
        return 2;
    }
    const char *dir = argv[1], *id = argv[2];
    char path[4096];
    snprintf(path, sizeof path, "%s/modelDescription.xml", dir);
    char *xml = read_file(path);
    CHECK(xml != NULL, "cannot read %s", path);
    if (!xml) return 1;
    CHECK(attr(xml, "guid=\"", guid, sizeof guid), "no guid in the model description");
    fmi2ValueReference vz = vr_of(xml, "tip.z"), vscale = vr_of(xml, "load_scale");
    fmi2ValueReference vmaxit = vr_of(xml, "analysis.max_iterations");
    CHECK(vz != (fmi2ValueReference)-1 && vscale != (fmi2ValueReference)-1, "tip.z / load_scale not found");

    /* golden data */
    double golden[10];
    FILE *g = fopen(argv[3], "r");
    CHECK(g != NULL, "cannot open %s", argv[3]);
    for (int k = 0; g && k < 10; k++) {
        double t;
        if (fscanf(g, "%lf %lf", &t, &golden[k]) != 2) golden[k] = NAN;
    }
    if (g) fclose(g);

    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, id);
    int nsym = load(&F, path);
    CHECK(nsym == 34, "resolved %d of 34 symbols", nsym);
    if (nsym != 34) return 1;
    snprintf(res_slash, sizeof res_slash, "file://%s/resources/", dir);
    snprintf(res_plain, sizeof res_plain, "file://%s/resources", dir);
    snprintf(res_short, sizeof res_short, "file:%s/resources", dir);

    CHECK(strcmp(F.fmi2GetTypesPlatform(), "default") == 0, "types platform");
    CHECK(strcmp(F.fmi2GetVersion(), "2.0") == 0, "version");

    /* 1. fmusim style: trailing slash, NULL memory callbacks, environment pointer, golden steps */
    double z1[20];
    {
        fmi2Component c = make("fmusim_style", res_slash, logger_formatting, fmi2True);
        CHECK(c != NULL, "instantiate (trailing slash)");
        CHECK(init(c, 1.0), "initialize");
        CHECK(run(c, 0, 1e-3, 20, vz, z1), "20 steps");
        double worst = 0;
        for (int k = 0; k < 10; k++) worst = fmax(worst, fabs(z1[k] - golden[k]));
        printf("Iso plate first 10 steps vs golden: max |dz| = %.3e m\n", worst);
        CHECK(worst < 5e-5, "golden first steps: %.3e", worst);
        fmi2Real lst = -1;
        fmi2Boolean term = 7;
        CHECK(F.fmi2GetRealStatus(c, fmi2LastSuccessfulTime, &lst) == fmi2OK && fabs(lst - 0.02) < 1e-15, "last time");
        CHECK(F.fmi2GetBooleanStatus(c, fmi2Terminated, &term) == fmi2OK && term == fmi2False, "terminated flag");
        fmi2Status st;
        CHECK(F.fmi2GetStatus(c, fmi2DoStepStatus, &st) == fmi2Discard, "DoStepStatus: Discard (synchronous)");
        CHECK(F.fmi2Terminate(c) == fmi2OK, "terminate");
        fmi2Real zt;
        CHECK(F.fmi2GetReal(c, &vz, 1, &zt) == fmi2OK && zt == z1[19], "final values after terminate");
        F.fmi2FreeInstance(c);
    }
    CHECK(log_calls > 0 && log_bad_env == 0, "componentEnvironment came back in all %d log calls (%d bad)", log_calls,
          log_bad_env);
    CHECK(log_bad_category == 0, "%d log calls with an undeclared category", log_bad_category);
    CHECK(log_bad_name == 0, "%d log calls with a wrong or uncopied instance name", log_bad_name);

    /* 2. resource locations: NULL, empty, no trailing slash, file:/ form; all give the same run */
    const char *locs[] = {NULL, "", res_plain, res_short};
    for (int i = 0; i < 4; i++) {
        fmi2Component c = make("location", locs[i], logger_raw, fmi2False);
        CHECK(c != NULL, "instantiate with resource location %s", locs[i] ? locs[i] : "NULL");
        if (!c) continue;
        double z[3];
        CHECK(init(c, 0.0) && run(c, 0, 1e-3, 3, vz, z) && z[2] == z1[2], "same run with location %d", i);
        F.fmi2FreeInstance(c);
    }

    /* 3. FMU state: save at 5, run to 10, restore, run again; serialized into a fresh instance */
    {
        fmi2Component c = make("state", res_plain, logger_formatting, fmi2False);
        CHECK(init(c, 0.0), "init");
        double z[10], a[5], b[5], d[5];
        CHECK(run(c, 0, 1e-3, 5, vz, z), "5 steps");
        fmi2FMUstate s = NULL;
        CHECK(F.fmi2GetFMUstate(c, &s) == fmi2OK && s != NULL, "get state");
        CHECK(run(c, 5, 1e-3, 5, vz, a), "to 10");
        CHECK(F.fmi2SetFMUstate(c, s) == fmi2OK, "set state");
        CHECK(run(c, 5, 1e-3, 5, vz, b), "to 10 again");
        CHECK(memcmp(a, b, sizeof a) == 0 && a[4] == z1[9] && b[0] == z1[5], "restored run identical");
        size_t n = 0;
        CHECK(F.fmi2SerializedFMUstateSize(c, s, &n) == fmi2OK && n > 100, "size %zu", n);
        fmi2Byte *bytes = malloc(n);
        CHECK(F.fmi2SerializeFMUstate(c, s, bytes, n) == fmi2OK, "serialize");
        CHECK(F.fmi2FreeFMUstate(c, &s) == fmi2OK && s == NULL, "free state");
        fmi2Component c2 = make("fresh", res_plain, logger_formatting, fmi2False);
        fmi2FMUstate s2 = NULL;
        CHECK(F.fmi2DeSerializeFMUstate(c2, bytes, n, &s2) == fmi2OK && s2, "deserialize in a fresh instance");
        CHECK(F.fmi2SetFMUstate(c2, s2) == fmi2OK, "set deserialized state");
        CHECK(run(c2, 5, 1e-3, 5, vz, d) && memcmp(a, d, sizeof a) == 0, "deserialized run identical");
        /* misuse of the state functions */
        int before = log_calls;
        bytes[n / 2] ^= 0x55;
        fmi2FMUstate s3 = NULL;
        CHECK(F.fmi2DeSerializeFMUstate(c2, bytes, n, &s3) == fmi2Error && s3 == NULL, "corrupted state refused");
        CHECK(log_calls > before && strstr(last_msg, "checksum"), "corruption logged: %s", last_msg);
        CHECK(F.fmi2Reset(c2) == fmi2OK, "reset after error");
        bytes[n / 2] ^= 0x55;
        CHECK(F.fmi2DeSerializeFMUstate(c2, bytes, n - 9, &s3) == fmi2Error, "truncated state refused");
        CHECK(strstr(last_msg, "bytes") != NULL, "truncation logged: %s", last_msg);
        F.fmi2Reset(c2);
        /* a state left unfreed is freed with its instance (valgrind checks) */
        CHECK(F.fmi2DeSerializeFMUstate(c2, bytes, n, &s3) == fmi2OK, "deserialize again");
        free(bytes);
        F.fmi2FreeInstance(c2);
        /* reset and rerun: identical to a fresh run */
        CHECK(F.fmi2Reset(c) == fmi2OK, "reset");
        double r[10];
        CHECK(init(c, 0.0) && run(c, 0, 1e-3, 10, vz, r) && memcmp(r, z1, sizeof r) == 0, "reset rerun identical");
        F.fmi2FreeInstance(c);
    }

    /* 4. start value: load_scale 2 doubles the first-step deflection (linear range) */
    {
        fmi2Component c = make("scaled", res_plain, logger_formatting, fmi2False);
        fmi2Real two = 2.0, z;
        CHECK(F.fmi2SetReal(c, &vscale, 1, &two) == fmi2OK, "set load_scale in instantiated");
        CHECK(init(c, 0.0) && run(c, 0, 1e-3, 1, vz, &z), "one step");
        double ratio = z / z1[0];
        printf("load_scale 2: first-step deflection ratio %.9f\n", ratio);
        CHECK(fabs(ratio - 2.0) < 1e-3, "ratio %.9f", ratio);
        fmi2Integer it = 0;
        CHECK(F.fmi2GetInteger(c, &vmaxit, 1, &it) == fmi2OK && it == 100, "integer parameter %d", it);
        F.fmi2FreeInstance(c);
    }

    /* 5. misuse: statuses and log lines, never a crash */
    {
        fmi2CallbackFunctions cb = {logger_formatting, NULL, NULL, NULL, &env_marker};
        int before = log_calls;
        CHECK(F.fmi2Instantiate("x", fmi2CoSimulation, "{wrong-guid}", res_plain, &cb, 0, 0) == NULL, "wrong GUID");
        CHECK(log_calls > before && strstr(last_msg, "GUID"), "wrong GUID logged: %s", last_msg);
        CHECK(F.fmi2Instantiate("x", fmi2ModelExchange, guid, res_plain, &cb, 0, 0) == NULL, "model exchange");
        CHECK(strstr(last_msg, "Model Exchange") != NULL, "ME logged: %s", last_msg);
        CHECK(F.fmi2Instantiate(NULL, fmi2CoSimulation, guid, res_plain, &cb, 0, 0) == NULL, "NULL name");
        CHECK(F.fmi2Instantiate("x", fmi2CoSimulation, guid, res_plain, NULL, 0, 0) == NULL, "NULL callbacks");
        CHECK(F.fmi2DoStep(NULL, 0, 1e-3, 1) == fmi2Error, "NULL component");
        CHECK(F.fmi2SetupExperiment(NULL, 0, 0, 0, 0, 0) == fmi2Error, "NULL component 2");
        F.fmi2FreeInstance(NULL);

        fmi2Component c = make("misuse", res_plain, logger_raw, fmi2False);
        CHECK(F.fmi2DoStep(c, 0, 1e-3, 1) == fmi2Error && strstr(last_msg, "not allowed"), "doStep before init: %s",
              last_msg);
        CHECK(F.fmi2Reset(c) == fmi2OK, "reset");
        fmi2Real v = 0;
        fmi2ValueReference bad = 99999;
        CHECK(init(c, 0.01), "init with stop time");
        CHECK(F.fmi2GetReal(c, &bad, 1, &v) == fmi2Error && strstr(last_msg, "99999"), "unknown vr: %s", last_msg);
        F.fmi2Reset(c);
        CHECK(init(c, 0.01), "init again");
        CHECK(F.fmi2GetReal(c, &vz, 1, NULL) == fmi2Error && strstr(last_msg, "NULL"), "NULL value: %s", last_msg);
        F.fmi2Reset(c);
        CHECK(init(c, 0.01), "init again");
        CHECK(F.fmi2GetReal(c, NULL, 0, NULL) == fmi2OK, "nvr = 0 with NULL arrays");
        fmi2Real nan = NAN, inf = INFINITY;
        CHECK(F.fmi2SetReal(c, &vscale, 1, &nan) == fmi2Discard && strstr(last_msg, "finite"), "NaN: %s", last_msg);
        CHECK(F.fmi2SetReal(c, &vscale, 1, &inf) == fmi2Discard, "Inf");
        CHECK(F.fmi2SetReal(c, &vz, 1, &v) == fmi2Error && strstr(last_msg, "output"), "set output: %s", last_msg);
        F.fmi2Reset(c);
        CHECK(init(c, 0.01), "init again");
        CHECK(F.fmi2SetInteger(c, &vmaxit, 1, &(fmi2Integer){5}) == fmi2Error && strstr(last_msg, "fixed"),
              "fixed parameter after init: %s", last_msg);
        F.fmi2Reset(c);
        CHECK(init(c, 0.01), "init again");
        CHECK(F.fmi2DoStep(c, 0.5, 1e-3, 1) == fmi2Error && strstr(last_msg, "currentCommunicationPoint"),
              "wrong communication point: %s", last_msg);
        F.fmi2Reset(c);
        CHECK(init(c, 0.01), "init again");
        CHECK(F.fmi2DoStep(c, 0.0, 0.02, 1) == fmi2Error && strstr(last_msg, "stopTime"), "past stop: %s", last_msg);
        F.fmi2Reset(c);
        CHECK(init(c, 0.01), "init again");
        CHECK(F.fmi2DoStep(c, 0.0, -1.0, 1) == fmi2Error, "negative step");
        F.fmi2Reset(c);
        CHECK(init(c, 0.01), "init again");
        fmi2Boolean bv;
        CHECK(F.fmi2GetBoolean(c, &vz, 1, &bv) == fmi2Error, "boolean get of a real");
        F.fmi2Reset(c);
        CHECK(init(c, 0.01), "init again");
        const char *cats[] = {"logNope"};
        CHECK(F.fmi2SetDebugLogging(c, fmi2True, 1, cats) == fmi2Error && strstr(last_msg, "logNope"),
              "unknown category: %s", last_msg);
        F.fmi2Reset(c);
        CHECK(init(c, 0.01), "init again");
        CHECK(F.fmi2CancelStep(c) == fmi2Error, "cancel step");
        F.fmi2Reset(c);
        CHECK(init(c, 0.01), "init again");
        CHECK(F.fmi2GetDirectionalDerivative(c, &vz, 1, &vscale, 1, &v, &v) == fmi2Error, "directional derivative");
        F.fmi2Reset(c);
        CHECK(F.fmi2SetFMUstate(c, (fmi2FMUstate)&env_marker) == fmi2Error, "foreign FMU state pointer");
        F.fmi2Reset(c);
        CHECK(F.fmi2Terminate(c) == fmi2Error, "terminate in instantiated");
        F.fmi2Reset(c);
        /* the shipped library has no test export */
        CHECK(dlsym(lib, "ancf_shell_fmi_test_panic") == NULL, "test panic symbol in the shipped library");
        F.fmi2FreeInstance(c);
        CHECK(log_unescaped == 0, "%d unescaped %% in raw log messages", log_unescaped);
    }

    /* 5b. a panic inside the FMU: error status, message, instance poisoned, host alive. Needs a
       build of the library with the test-panic feature (argv[4]), whose extra export panics
       inside the FMI boundary. */
    if (argc > 4) {
        void *shipped = lib;
        Fmi P;
        CHECK(load(&P, argv[4]) > 0, "load %s", argv[4]);
        void *test_lib = lib;
        lib = shipped;
        typedef fmi2Status panicTYPE(fmi2Component);
        panicTYPE *boom = (panicTYPE *)dlsym(test_lib, "ancf_shell_fmi_test_panic");
        CHECK(boom != NULL, "test panic symbol");
        fmi2CallbackFunctions cb = {logger_formatting, NULL, NULL, NULL, &env_marker};
        snprintf(expected_name, sizeof expected_name, "%s", "panic");
        given_name_ptr = NULL;
        fmi2Component p = P.fmi2Instantiate("panic", fmi2CoSimulation, guid, res_plain, &cb, fmi2False, fmi2True);
        CHECK(p != NULL, "instantiate with the test build");
        if (boom && p) {
            CHECK(boom(p) == fmi2Error && strstr(last_msg, "panic"), "panic -> fmi2Error: %s", last_msg);
            CHECK(P.fmi2EnterInitializationMode(p) == fmi2Error, "poisoned after panic");
            CHECK(P.fmi2Reset(p) == fmi2OK && P.fmi2SetupExperiment(p, fmi2False, 0.0, 0.0, fmi2False, 0.0) == fmi2OK
                      && P.fmi2EnterInitializationMode(p) == fmi2OK && P.fmi2ExitInitializationMode(p) == fmi2OK,
                  "usable after reset");
        }
        if (p) P.fmi2FreeInstance(p);
    }

    /* 6. two instances at once, different parameters, independent */
    {
        fmi2Component a = make("a", res_plain, logger_formatting, fmi2False);
        fmi2Component b = make("b", res_plain, logger_formatting, fmi2False);
        fmi2Real half = 0.5;
        F.fmi2SetReal(b, &vscale, 1, &half);
        CHECK(init(a, 0.0) && init(b, 0.0), "init both");
        double za[5], zb[5];
        int ok = 1;
        for (int k = 0; k < 5; k++) { /* interleaved */
            ok &= run(a, k, 1e-3, 1, vz, &za[k]);
            ok &= run(b, k, 1e-3, 1, vz, &zb[k]);
        }
        CHECK(ok && memcmp(za, z1, sizeof za) == 0, "instance a unaffected by b");
        CHECK(fabs(zb[0] / za[0] - 0.5) < 1e-3, "instance b scaled");
        F.fmi2FreeInstance(a);
        F.fmi2FreeInstance(b);
    }

    /* 7. unload and load again */
    dlclose(lib);
    nsym = load(&F, path);
    CHECK(nsym == 34, "reload");
    {
        fmi2Component c = make("reloaded", res_plain, logger_formatting, fmi2False);
        double z[2];
        CHECK(c && init(c, 0.0) && run(c, 0, 1e-3, 2, vz, z) && z[1] == z1[1], "run after reload");
        F.fmi2FreeInstance(c);
    }
    dlclose(lib);
    free(xml);
    printf("%d passed, %d failed\n", passed, failed);
    return failed ? 1 : 0;
}
