/* The FMI 3.0 types used by the prototypes of ancf_shell.h, declared by the ancf-shell project
 * so that the header can be used on its own, from C (C99 or later) and C++.
 *
 * The declarations follow the FMI 3.0 standard (its fmi3PlatformTypes.h and
 * fmi3FunctionTypes.h): same names, same types, same values. c_tests/abi_check3.c compiles them
 * together with the standard's headers, where any difference is a compile error.
 *
 * Using both: include the standard's headers first, then ancf_shell.h. The scalar typedefs are
 * then repeated identically (allowed in C11 and C++), and the enumerations and callback types
 * are taken from the standard's fmi3FunctionTypes.h. */
#ifndef ANCF_SHELL_FMI3_TYPES_H
#define ANCF_SHELL_FMI3_TYPES_H

#include <stddef.h>
#include <stdint.h>
#ifndef __cplusplus
#include <stdbool.h>
#endif

/* An FMU instance. */
typedef void *fmi3Instance;
/* The master's pointer, passed back in every callback. */
typedef void *fmi3InstanceEnvironment;
/* A saved FMU state. */
typedef void *fmi3FMUState;
/* Value references of the variables (modelDescription.xml, valueReference). */
typedef uint32_t fmi3ValueReference;
typedef float fmi3Float32;
typedef double fmi3Float64;
typedef int8_t fmi3Int8;
typedef uint8_t fmi3UInt8;
typedef int16_t fmi3Int16;
typedef uint16_t fmi3UInt16;
typedef int32_t fmi3Int32;
typedef uint32_t fmi3UInt32;
typedef int64_t fmi3Int64;
typedef uint64_t fmi3UInt64;
typedef bool fmi3Boolean;
typedef char fmi3Char;
typedef const fmi3Char *fmi3String;
typedef uint8_t fmi3Byte;
typedef const fmi3Byte *fmi3Binary;
typedef bool fmi3Clock;

#ifndef fmi3FunctionTypes_h
/* The status every function returns. */
typedef enum { fmi3OK, fmi3Warning, fmi3Discard, fmi3Error, fmi3Fatal } fmi3Status;
typedef enum {
    fmi3Independent,
    fmi3Constant,
    fmi3Fixed,
    fmi3Tunable,
    fmi3Discrete,
    fmi3Dependent
} fmi3DependencyKind;
typedef enum { fmi3IntervalNotYetKnown, fmi3IntervalUnchanged, fmi3IntervalChanged } fmi3IntervalQualifier;

/* The master's logger: status, category and a plain-text message. */
typedef void (*fmi3LogMessageCallback)(fmi3InstanceEnvironment instanceEnvironment, fmi3Status status,
                                       fmi3String category, fmi3String message);
typedef void (*fmi3ClockUpdateCallback)(fmi3InstanceEnvironment instanceEnvironment);
typedef void (*fmi3IntermediateUpdateCallback)(fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3Float64 intermediateUpdateTime,
                                               fmi3Boolean intermediateVariableSetRequested,
                                               fmi3Boolean intermediateVariableGetAllowed,
                                               fmi3Boolean intermediateStepFinished,
                                               fmi3Boolean canReturnEarly,
                                               fmi3Boolean *earlyReturnRequested,
                                               fmi3Float64 *earlyReturnTime);
typedef void (*fmi3LockPreemptionCallback)(void);
typedef void (*fmi3UnlockPreemptionCallback)(void);
#endif

#endif /* ANCF_SHELL_FMI3_TYPES_H */
