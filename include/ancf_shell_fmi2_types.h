/* The FMI 2.0 types used by the prototypes of ancf_shell.h, declared by the ancf-shell project
 * so that the header can be used on its own, from C (C99 or later) and C++.
 *
 * The declarations follow the FMI 2.0 standard (its fmi2TypesPlatform.h and
 * fmi2FunctionTypes.h): same names, same types, same values. c_tests/abi_check.c compiles them
 * together with the standard's headers, where any difference is a compile error.
 *
 * Using both: include the standard's headers first, then ancf_shell.h. The scalar and
 * callback typedefs are then repeated identically (allowed in C11 and C++), and the
 * enumerations and the callback struct, which C does not allow twice, are taken from the
 * standard's fmi2FunctionTypes.h. */
#ifndef ANCF_SHELL_FMI2_TYPES_H
#define ANCF_SHELL_FMI2_TYPES_H

#include <stddef.h>

/* The platform: "default" (the FMU's binaries use these C types). */
#define fmi2TypesPlatform "default"
/* The version of the FMI standard these declarations belong to. */
#define fmi2Version "2.0"

/* An FMU instance. */
typedef void *fmi2Component;
/* The master's pointer, passed back in every callback. */
typedef void *fmi2ComponentEnvironment;
/* A saved FMU state. */
typedef void *fmi2FMUstate;
/* Value references of the variables (modelDescription.xml, valueReference). */
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
/* fmi2True or fmi2False. */
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
/* An element of a serialized FMU state. */
typedef char fmi2Byte;

#define fmi2True 1
#define fmi2False 0

#ifndef fmi2FunctionTypes_h
/* Status of every FMI call. */
typedef enum {
    fmi2OK,
    fmi2Warning,
    fmi2Discard,
    fmi2Error,
    fmi2Fatal,
    fmi2Pending
} fmi2Status;

/* The interface asked for in fmi2Instantiate (ancf-shell is Co-Simulation only). */
typedef enum {
    fmi2ModelExchange,
    fmi2CoSimulation
} fmi2Type;

/* What fmi2GetStatus and its typed variants report. */
typedef enum {
    fmi2DoStepStatus,
    fmi2PendingStatus,
    fmi2LastSuccessfulTime,
    fmi2Terminated
} fmi2StatusKind;
#endif

/* The master's logger: message is a printf format (ancf-shell passes no further arguments). */
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment componentEnvironment,
                                   fmi2String instanceName,
                                   fmi2Status status,
                                   fmi2String category,
                                   fmi2String message,
                                   ...);
/* Memory callbacks (ancf-shell never calls them: they may be NULL). */
typedef void *(*fmi2CallbackAllocateMemory)(size_t nobj, size_t size);
typedef void (*fmi2CallbackFreeMemory)(void *obj);
/* Asynchronous steps (ancf-shell steps synchronously: it may be NULL). */
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment componentEnvironment, fmi2Status status);

#ifndef fmi2FunctionTypes_h
/* The callbacks handed to fmi2Instantiate (copied there). */
typedef struct {
    fmi2CallbackLogger logger;
    fmi2CallbackAllocateMemory allocateMemory;
    fmi2CallbackFreeMemory freeMemory;
    fmi2StepFinished stepFinished;
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;
#endif

#endif /* ANCF_SHELL_FMI2_TYPES_H */
