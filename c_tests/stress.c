/* Life-cycle and thread stress for the ancf-shell FMU, written like an importer (dlopen of
 * binaries/linux64/<id>.so from an unpacked FMU, symbols through the types of fmi2Functions.h).
 *
 *   stress loop    UNPACKED_FMU_DIR MODEL_IDENTIFIER ROUNDS
 *       ROUNDS x (dlopen, instantiate, initialize, 3 steps, get/serialize/free an FMU state,
 *       free the instance, call it again after the free and free it twice — both must be
 *       refused without touching freed memory — dlclose). Prints the resident set size after
 *       the first tenth of the rounds and at the end; fails when it grows by more than 2 MiB.
 *       Meant to run under valgrind memcheck: no leak, no invalid access.
 *   stress threads UNPACKED_FMU_DIR MODEL_IDENTIFIER INSTANCES
 *       INSTANCES instances, each with its own load_scale, step 40 times on one thread each, all
 *       at once; then the same runs one after another on the main thread. The tip histories
 *       must be bit-identical.
 *
 * Prints "N passed, M failed" and exits non-zero on any failure. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fmi2Functions.h"
#include "model_description.h"

static int passed = 0, failed = 0;
#define CHECK(cond, ...)                                \
    do {                                                \
        if (cond) {                                     \
            passed++;                                   \
        } else {                                        \
            failed++;                                   \
            printf("FAIL %s:%d: ", __FILE__, __LINE__); \
            printf(__VA_ARGS__);                        \
            printf("\n");                               \
        }                                               \
    } while (0)

typedef struct {
    void *lib;
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2DoStepTYPE *do_step;
    fmi2GetRealTYPE *get_real;
    fmi2SetRealTYPE *set_real;
    fmi2GetFMUstateTYPE *get_state;
    fmi2FreeFMUstateTYPE *free_state;
    fmi2SerializedFMUstateSizeTYPE *state_size;
    fmi2SerializeFMUstateTYPE *serialize;
    fmi2TerminateTYPE *terminate;
} Fmi;

static int load(Fmi *f, const char *path) {
    f->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!f->lib) {
        printf("dlopen %s: %s\n", path, dlerror());
        return 0;
    }
#define SYM(field, name) f->field = (name##TYPE *)dlsym(f->lib, #name)
    SYM(instantiate, fmi2Instantiate);
    SYM(free_instance, fmi2FreeInstance);
    SYM(setup, fmi2SetupExperiment);
    SYM(enter, fmi2EnterInitializationMode);
    SYM(exit_init, fmi2ExitInitializationMode);
    SYM(do_step, fmi2DoStep);
    SYM(get_real, fmi2GetReal);
    SYM(set_real, fmi2SetReal);
    SYM(get_state, fmi2GetFMUstate);
    SYM(free_state, fmi2FreeFMUstate);
    SYM(state_size, fmi2SerializedFMUstateSize);
    SYM(serialize, fmi2SerializeFMUstate);
    SYM(terminate, fmi2Terminate);
#undef SYM
    return f->instantiate && f->free_instance && f->setup && f->enter && f->exit_init && f->do_step && f->get_real &&
           f->set_real && f->get_state && f->free_state && f->state_size && f->serialize && f->terminate;
}

/* A silent, thread-safe logger that counts the messages of status Error or worse. */
static int errors_logged = 0;
static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env, (void)name, (void)category;
    if (status >= fmi2Error) {
        __atomic_fetch_add(&errors_logged, 1, __ATOMIC_SEQ_CST);
        if (getenv("STRESS_VERBOSE")) printf("  log: %s\n", message);
    }
}

static char guid[128], resources[8192], library[8192];
static fmi2ValueReference vz, vscale;


static fmi2Component make(Fmi *f, const char *name) {
    fmi2CallbackFunctions cb = {logger, NULL, NULL, NULL, NULL};
    return f->instantiate(name, fmi2CoSimulation, guid, resources, &cb, fmi2False, fmi2False);
}

static int init(Fmi *f, fmi2Component c, double scale) {
    if (f->setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK) return 0;
    if (f->set_real(c, &vscale, 1, &scale) != fmi2OK) return 0;
    if (f->enter(c) != fmi2OK) return 0;
    return f->exit_init(c) == fmi2OK;
}

/* steps k = 0..n-1 of the grid k h, storing tip z */
static int run(Fmi *f, fmi2Component c, double h, int n, double *z) {
    for (int k = 0; k < n; k++) {
        double tc = k * h;
        if (f->do_step(c, tc, (k + 1) * h - tc, fmi2True) != fmi2OK) return 0;
        if (f->get_real(c, &vz, 1, &z[k]) != fmi2OK) return 0;
    }
    return 1;
}

static long rss_kib(void) {
    FILE *f = fopen("/proc/self/statm", "r");
    long pages = 0, resident = 0;
    if (f) {
        if (fscanf(f, "%ld %ld", &pages, &resident) != 2) resident = 0;
        fclose(f);
    }
    return resident * (sysconf(_SC_PAGESIZE) / 1024);
}

static int loop(int rounds) {
    long rss_early = 0;
    for (int r = 0; r < rounds; r++) {
        Fmi f;
        if (!load(&f, library)) {
            CHECK(0, "round %d: load", r);
            return 1;
        }
        fmi2Component c = make(&f, "loop");
        CHECK(c != NULL, "round %d: instantiate", r);
        if (!c) return 1;
        double z[3];
        CHECK(init(&f, c, 1.0) && run(&f, c, 1e-3, 3, z), "round %d: initialize and step", r);
        fmi2FMUstate s = NULL;
        size_t n = 0;
        CHECK(f.get_state(c, &s) == fmi2OK && f.state_size(c, s, &n) == fmi2OK && n > 0, "round %d: state", r);
        char *bytes = malloc(n);
        CHECK(f.serialize(c, s, bytes, n) == fmi2OK, "round %d: serialize", r);
        free(bytes);
        CHECK(f.free_state(c, &s) == fmi2OK && s == NULL, "round %d: free state", r);
        if (r % 2 == 0) CHECK(f.terminate(c) == fmi2OK, "round %d: terminate", r);
        f.free_instance(c);
        /* use after free and double free: refused, the freed memory is not touched */
        int before = errors_logged;
        double zz;
        CHECK(f.do_step(c, 3e-3, 1e-3, fmi2True) == fmi2Error, "round %d: step after free", r);
        CHECK(f.get_real(c, &vz, 1, &zz) == fmi2Error, "round %d: get after free", r);
        f.free_instance(c);
        CHECK(errors_logged == before, "round %d: a freed instance has no logger to call", r);
        CHECK(dlclose(f.lib) == 0, "round %d: dlclose", r);
        if (r + 1 == (rounds + 9) / 10) rss_early = rss_kib();
    }
    long rss_end = rss_kib();
    printf("%d rounds: resident set %ld KiB after %d rounds, %ld KiB at the end (growth %ld KiB)\n", rounds, rss_early,
           (rounds + 9) / 10, rss_end, rss_end - rss_early);
    /* under valgrind the tool's own tables grow with every dlopen: the leak summary judges there */
    if (!getenv("STRESS_NO_RSS_CHECK"))
        CHECK(rss_end - rss_early <= 2048, "resident set grew by %ld KiB", rss_end - rss_early);
    return 0;
}

#define STEPS 40
typedef struct {
    Fmi *f;
    int index;
    double z[STEPS];
    int ok;
} Job;

static void *job(void *arg) {
    Job *j = arg;
    char name[32];
    snprintf(name, sizeof name, "inst%d", j->index);
    fmi2Component c = make(j->f, name);
    j->ok = c != NULL && init(j->f, c, 1.0 + 0.1 * j->index) && run(j->f, c, 1e-3, STEPS, j->z);
    if (c) j->f->free_instance(c);
    return NULL;
}

static int threads(int count) {
    Fmi f;
    if (!load(&f, library)) {
        CHECK(0, "load");
        return 1;
    }
    Job *together = calloc((size_t)count, sizeof(Job));
    Job *alone = calloc((size_t)count, sizeof(Job));
    pthread_t *tid = calloc((size_t)count, sizeof(pthread_t));
    for (int i = 0; i < count; i++) {
        together[i] = (Job){&f, i, {0}, 0};
        alone[i] = (Job){&f, i, {0}, 0};
        CHECK(pthread_create(&tid[i], NULL, job, &together[i]) == 0, "thread %d", i);
    }
    for (int i = 0; i < count; i++) pthread_join(tid[i], NULL);
    for (int i = 0; i < count; i++) job(&alone[i]);
    int same = 0;
    for (int i = 0; i < count; i++) {
        CHECK(together[i].ok && alone[i].ok, "instance %d ran", i);
        int eq = memcmp(together[i].z, alone[i].z, sizeof together[i].z) == 0;
        CHECK(eq, "instance %d: on a thread %.17g, alone %.17g", i, together[i].z[STEPS - 1], alone[i].z[STEPS - 1]);
        same += eq;
    }
    /* the load scales differ, so the runs must too (the comparison is not vacuous) */
    CHECK(count < 2 || together[0].z[STEPS - 1] != together[1].z[STEPS - 1], "different loads, different results");
    printf("%d instances on %d threads at once: %d of %d tip histories (%d steps) bit-identical to one-by-one runs\n",
           count, count, same, count, STEPS);
    free(together);
    free(alone);
    free(tid);
    dlclose(f.lib);
    return 0;
}

int main(int argc, char **argv) {
    if (argc < 5) {
        printf("usage: %s loop|threads UNPACKED_FMU_DIR MODEL_IDENTIFIER COUNT\n", argv[0]);
        return 2;
    }
    const char *mode = argv[1], *dir = argv[2], *id = argv[3];
    int count = atoi(argv[4]);
    char path[4096];
    snprintf(path, sizeof path, "%s/modelDescription.xml", dir);
    char *xml = read_file(path);
    CHECK(xml != NULL, "cannot read %s", path);
    if (!xml) return 1;
    CHECK(attr(xml, "guid=\"", guid, sizeof guid), "no guid");
    vz = vr_of(xml, "tip.z");
    vscale = vr_of(xml, "load_scale");
    free(xml);
    CHECK(vz != (fmi2ValueReference)-1 && vscale != (fmi2ValueReference)-1, "tip.z / load_scale not found");
    /* a resource URI with the spaces and braces percent-encoded */
    char enc[4096];
    size_t k = 0;
    for (const char *p = dir; *p && k + 4 < sizeof enc; p++) {
        if (*p == ' ' || *p == '{' || *p == '}') k += (size_t)snprintf(enc + k, 4, "%%%02X", (unsigned char)*p);
        else enc[k++] = *p;
    }
    enc[k] = 0;
    snprintf(resources, sizeof resources, "file://%s/resources", enc);
    snprintf(library, sizeof library, "%s/binaries/linux64/%s.so", dir, id);
    if (strcmp(mode, "loop") == 0) loop(count);
    else if (strcmp(mode, "threads") == 0) threads(count);
    else CHECK(0, "unknown mode %s", mode);
    printf("%d passed, %d failed\n", passed, failed);
    return failed ? 1 : 0;
}
