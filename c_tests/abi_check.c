/* Compile-only ABI check: the project's header (include/ancf_shell.h with its FMI 2.0 types,
 * include/ancf_shell_fmi2_types.h) against the standard's declarations (fmi2Functions.h and the
 * headers it includes, shipped in the fmpy package under fmpy/c-code/). Built with -std=c11
 * -Wall -Werror -fsyntax-only; any disagreement is a compile error:
 *
 * 1. The standard's headers first, then ours. Each scalar and callback typedef of ours repeats
 *    one of the standard's, which C11 allows only for the same type ("conflicting types"
 *    otherwise); each macro (fmi2True, fmi2False, fmi2TypesPlatform, fmi2Version) repeats one,
 *    where a different value is a "redefined" error. Every export is assigned to its official
 *    function type: a prototype that differs is a "conflicting types" error. The generated
 *    typedef check (TYPES_CHECK, from c_tests/cbindgen-types.toml) does the same for the Rust
 *    aliases of the scalar types.
 * 2. Our enumerations and callback struct, which C does not allow twice (ours step aside when the
 *    standard's fmi2FunctionTypes.h came first), are read a second time under other names and
 *    compared with the standard's by static assertions: every enumerator's value, every field's
 *    offset, size and type, the sizes. */
#include <stddef.h>

#include "fmi2Functions.h"
#include "ancf_shell.h"
#ifdef TYPES_CHECK
#include TYPES_CHECK
#endif

/* ---------------------------------------------------------------- 1. prototypes */
#define SAME(name) static name##TYPE *const check_##name = name;
SAME(fmi2GetTypesPlatform) SAME(fmi2GetVersion) SAME(fmi2SetDebugLogging) SAME(fmi2Instantiate)
SAME(fmi2FreeInstance) SAME(fmi2SetupExperiment) SAME(fmi2EnterInitializationMode)
SAME(fmi2ExitInitializationMode) SAME(fmi2Terminate) SAME(fmi2Reset) SAME(fmi2GetReal)
SAME(fmi2GetInteger) SAME(fmi2GetBoolean) SAME(fmi2GetString) SAME(fmi2SetReal) SAME(fmi2SetInteger)
SAME(fmi2SetBoolean) SAME(fmi2SetString) SAME(fmi2GetFMUstate) SAME(fmi2SetFMUstate)
SAME(fmi2FreeFMUstate) SAME(fmi2SerializedFMUstateSize) SAME(fmi2SerializeFMUstate)
SAME(fmi2DeSerializeFMUstate) SAME(fmi2GetDirectionalDerivative) SAME(fmi2SetRealInputDerivatives)
SAME(fmi2GetRealOutputDerivatives) SAME(fmi2DoStep) SAME(fmi2CancelStep) SAME(fmi2GetStatus)
SAME(fmi2GetRealStatus) SAME(fmi2GetIntegerStatus) SAME(fmi2GetBooleanStatus) SAME(fmi2GetStringStatus)

/* ---------------------------------------------------------------- 2. enumerations and struct */
/* ours again, as if the standard's had not been seen, renamed to ours_... */
#undef ANCF_SHELL_FMI2_TYPES_H
#undef fmi2FunctionTypes_h
#define fmi2Status ours_fmi2Status
#define fmi2OK ours_fmi2OK
#define fmi2Warning ours_fmi2Warning
#define fmi2Discard ours_fmi2Discard
#define fmi2Error ours_fmi2Error
#define fmi2Fatal ours_fmi2Fatal
#define fmi2Pending ours_fmi2Pending
#define fmi2Type ours_fmi2Type
#define fmi2ModelExchange ours_fmi2ModelExchange
#define fmi2CoSimulation ours_fmi2CoSimulation
#define fmi2StatusKind ours_fmi2StatusKind
#define fmi2DoStepStatus ours_fmi2DoStepStatus
#define fmi2PendingStatus ours_fmi2PendingStatus
#define fmi2LastSuccessfulTime ours_fmi2LastSuccessfulTime
#define fmi2Terminated ours_fmi2Terminated
#define fmi2CallbackLogger ours_fmi2CallbackLogger
#define fmi2StepFinished ours_fmi2StepFinished
#define fmi2CallbackFunctions ours_fmi2CallbackFunctions
#include "ancf_shell_fmi2_types.h"
#undef fmi2Status
#undef fmi2OK
#undef fmi2Warning
#undef fmi2Discard
#undef fmi2Error
#undef fmi2Fatal
#undef fmi2Pending
#undef fmi2Type
#undef fmi2ModelExchange
#undef fmi2CoSimulation
#undef fmi2StatusKind
#undef fmi2DoStepStatus
#undef fmi2PendingStatus
#undef fmi2LastSuccessfulTime
#undef fmi2Terminated
#undef fmi2CallbackLogger
#undef fmi2StepFinished
#undef fmi2CallbackFunctions

#define SAME_VALUE(e) _Static_assert((int)ours_##e == (int)e, #e " differs from the standard's");
SAME_VALUE(fmi2OK) SAME_VALUE(fmi2Warning) SAME_VALUE(fmi2Discard) SAME_VALUE(fmi2Error)
SAME_VALUE(fmi2Fatal) SAME_VALUE(fmi2Pending) SAME_VALUE(fmi2ModelExchange) SAME_VALUE(fmi2CoSimulation)
SAME_VALUE(fmi2DoStepStatus) SAME_VALUE(fmi2PendingStatus) SAME_VALUE(fmi2LastSuccessfulTime)
SAME_VALUE(fmi2Terminated)

#define SAME_SIZE(t) _Static_assert(sizeof(ours_##t) == sizeof(t), "the size of " #t " differs");
SAME_SIZE(fmi2Status) SAME_SIZE(fmi2Type) SAME_SIZE(fmi2StatusKind) SAME_SIZE(fmi2CallbackFunctions)

/* A field at the same offset with the same size; its type, where no enumeration is part of it. */
#define OURS(f) (((ours_fmi2CallbackFunctions *)0)->f)
#define THEIRS(f) (((fmi2CallbackFunctions *)0)->f)
#define SAME_FIELD(f)                                                                             \
    _Static_assert(offsetof(ours_fmi2CallbackFunctions, f) == offsetof(fmi2CallbackFunctions, f) && \
                       sizeof OURS(f) == sizeof THEIRS(f),                                        \
                   "fmi2CallbackFunctions." #f " differs");
#define SAME_FIELD_TYPE(f, t) _Static_assert(_Generic(OURS(f), t: 1, default: 0), "fmi2CallbackFunctions." #f);
SAME_FIELD(logger) SAME_FIELD(allocateMemory) SAME_FIELD(freeMemory) SAME_FIELD(stepFinished)
SAME_FIELD(componentEnvironment)
SAME_FIELD_TYPE(allocateMemory, fmi2CallbackAllocateMemory)
SAME_FIELD_TYPE(freeMemory, fmi2CallbackFreeMemory)
SAME_FIELD_TYPE(componentEnvironment, fmi2ComponentEnvironment)
/* logger and stepFinished name fmi2CallbackLogger and fmi2StepFinished, whose typedefs part 1
 * compared (with the standard's fmi2Status, equal to ours by the assertions above). */

int main(void) { return check_fmi2GetReal != 0 ? 0 : 1; }
