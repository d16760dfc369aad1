/* Helpers shared by the C test programs: reading a file and picking attributes out of
 * modelDescription.xml (enough for the GUID and value references of our own FMUs; not a
 * general XML parser). Include after fmi2Functions.h. */
#ifndef ANCF_TEST_MODEL_DESCRIPTION_H
#define ANCF_TEST_MODEL_DESCRIPTION_H
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The whole file, NUL-terminated (malloc'd; the caller frees it), or NULL. */
static char *read_file(const char *path) {
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *b = malloc((size_t)n + 1);
    if (fread(b, 1, (size_t)n, f) != (size_t)n) n = 0;
    b[n] = 0;
    fclose(f);
    return b;
}

/* Copies the value after the first occurrence of `key` (up to the next quote) into out. */
static int attr(const char *xml, const char *key, char *out, size_t n) {
    const char *p = strstr(xml, key);
    if (!p) return 0;
    p += strlen(key);
    const char *q = strchr(p, '"');
    if (!q || (size_t)(q - p) >= n) return 0;
    memcpy(out, p, (size_t)(q - p));
    out[q - p] = 0;
    return 1;
}

/* The value reference of the variable `name`, or (fmi2ValueReference)-1. */
static fmi2ValueReference vr_of(const char *xml, const char *name) {
    char key[256], val[32];
    snprintf(key, sizeof key, "name=\"%s\" valueReference=\"", name);
    if (!attr(xml, key, val, sizeof val)) return (fmi2ValueReference)-1;
    return (fmi2ValueReference)strtoul(val, NULL, 10);
}
#endif
