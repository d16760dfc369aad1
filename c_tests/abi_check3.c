/* Compile-only ABI check of the FMI 3.0 exports: the project's header (include/ancf_shell.h with
 * its FMI 3.0 types, include/ancf_shell_fmi3_types.h) against the standard's declarations
 * (fmi3Functions.h and the headers it includes, shipped in the fmpy package under fmpy/c-code/).
 * Built with -std=c11 -Wall -Werror -fsyntax-only; any disagreement is a compile error:
 *
 * 1. The standard's headers first, then ours. Each scalar typedef of ours repeats one of the
 *    standard's, which C11 allows only for the same type ("conflicting types" otherwise). Every
 *    export is assigned to its official function type: a prototype that differs is a
 *    "conflicting types" error. The generated typedef check (TYPES_CHECK, from
 *    c_tests/cbindgen-types.toml) does the same for the Rust aliases of the scalar types.
 * 2. Our enumerations and callback types, which C does not allow twice (ours step aside when the
 *    standard's fmi3FunctionTypes.h came first), are read a second time under other names and
 *    compared with the standard's by static assertions: every enumerator's value, the sizes. */
#include <stddef.h>

#include "fmi3Functions.h"
#include "ancf_shell.h"
#ifdef TYPES_CHECK
#include TYPES_CHECK
#endif

/* ---------------------------------------------------------------- 1. prototypes (all 75) */
#define SAME(name) static name##TYPE *const check_##name = name;
SAME(fmi3ActivateModelPartition) SAME(fmi3CompletedIntegratorStep) SAME(fmi3DeserializeFMUState)
SAME(fmi3DoStep) SAME(fmi3EnterConfigurationMode) SAME(fmi3EnterContinuousTimeMode)
SAME(fmi3EnterEventMode) SAME(fmi3EnterInitializationMode) SAME(fmi3EnterStepMode)
SAME(fmi3EvaluateDiscreteStates) SAME(fmi3ExitConfigurationMode) SAME(fmi3ExitInitializationMode)
SAME(fmi3FreeFMUState) SAME(fmi3FreeInstance) SAME(fmi3GetAdjointDerivative) SAME(fmi3GetBinary)
SAME(fmi3GetBoolean) SAME(fmi3GetClock) SAME(fmi3GetContinuousStateDerivatives)
SAME(fmi3GetContinuousStates) SAME(fmi3GetDirectionalDerivative) SAME(fmi3GetEventIndicators)
SAME(fmi3GetFMUState) SAME(fmi3GetFloat32) SAME(fmi3GetFloat64) SAME(fmi3GetInt16)
SAME(fmi3GetInt32) SAME(fmi3GetInt64) SAME(fmi3GetInt8) SAME(fmi3GetIntervalDecimal)
SAME(fmi3GetIntervalFraction) SAME(fmi3GetNominalsOfContinuousStates)
SAME(fmi3GetNumberOfContinuousStates) SAME(fmi3GetNumberOfEventIndicators)
SAME(fmi3GetNumberOfVariableDependencies) SAME(fmi3GetOutputDerivatives) SAME(fmi3GetShiftDecimal)
SAME(fmi3GetShiftFraction) SAME(fmi3GetString) SAME(fmi3GetUInt16) SAME(fmi3GetUInt32)
SAME(fmi3GetUInt64) SAME(fmi3GetUInt8) SAME(fmi3GetVariableDependencies) SAME(fmi3GetVersion)
SAME(fmi3InstantiateCoSimulation) SAME(fmi3InstantiateModelExchange)
SAME(fmi3InstantiateScheduledExecution) SAME(fmi3Reset) SAME(fmi3SerializeFMUState)
SAME(fmi3SerializedFMUStateSize) SAME(fmi3SetBinary) SAME(fmi3SetBoolean) SAME(fmi3SetClock)
SAME(fmi3SetContinuousStates) SAME(fmi3SetDebugLogging) SAME(fmi3SetFMUState) SAME(fmi3SetFloat32)
SAME(fmi3SetFloat64) SAME(fmi3SetInt16) SAME(fmi3SetInt32) SAME(fmi3SetInt64) SAME(fmi3SetInt8)
SAME(fmi3SetIntervalDecimal) SAME(fmi3SetIntervalFraction) SAME(fmi3SetShiftDecimal)
SAME(fmi3SetShiftFraction) SAME(fmi3SetString) SAME(fmi3SetTime) SAME(fmi3SetUInt16)
SAME(fmi3SetUInt32) SAME(fmi3SetUInt64) SAME(fmi3SetUInt8) SAME(fmi3Terminate)
SAME(fmi3UpdateDiscreteStates)

/* ---------------------------------------------------------------- 2. enumerations, callbacks */
#undef ANCF_SHELL_FMI3_TYPES_H
#undef fmi3FunctionTypes_h
#define fmi3Status ours_fmi3Status
#define fmi3OK ours_fmi3OK
#define fmi3Warning ours_fmi3Warning
#define fmi3Discard ours_fmi3Discard
#define fmi3Error ours_fmi3Error
#define fmi3Fatal ours_fmi3Fatal
#define fmi3DependencyKind ours_fmi3DependencyKind
#define fmi3Independent ours_fmi3Independent
#define fmi3Constant ours_fmi3Constant
#define fmi3Fixed ours_fmi3Fixed
#define fmi3Tunable ours_fmi3Tunable
#define fmi3Discrete ours_fmi3Discrete
#define fmi3Dependent ours_fmi3Dependent
#define fmi3IntervalQualifier ours_fmi3IntervalQualifier
#define fmi3IntervalNotYetKnown ours_fmi3IntervalNotYetKnown
#define fmi3IntervalUnchanged ours_fmi3IntervalUnchanged
#define fmi3IntervalChanged ours_fmi3IntervalChanged
#define fmi3LogMessageCallback ours_fmi3LogMessageCallback
#define fmi3ClockUpdateCallback ours_fmi3ClockUpdateCallback
#define fmi3IntermediateUpdateCallback ours_fmi3IntermediateUpdateCallback
#define fmi3LockPreemptionCallback ours_fmi3LockPreemptionCallback
#define fmi3UnlockPreemptionCallback ours_fmi3UnlockPreemptionCallback
#include "ancf_shell_fmi3_types.h"
#undef fmi3Status
#undef fmi3OK
#undef fmi3Warning
#undef fmi3Discard
#undef fmi3Error
#undef fmi3Fatal
#undef fmi3DependencyKind
#undef fmi3Independent
#undef fmi3Constant
#undef fmi3Fixed
#undef fmi3Tunable
#undef fmi3Discrete
#undef fmi3Dependent
#undef fmi3IntervalQualifier
#undef fmi3IntervalNotYetKnown
#undef fmi3IntervalUnchanged
#undef fmi3IntervalChanged
#undef fmi3LogMessageCallback
#undef fmi3ClockUpdateCallback
#undef fmi3IntermediateUpdateCallback
#undef fmi3LockPreemptionCallback
#undef fmi3UnlockPreemptionCallback

#define SAME_VALUE(e) _Static_assert((int)ours_##e == (int)e, #e " differs from the standard's");
SAME_VALUE(fmi3OK) SAME_VALUE(fmi3Warning) SAME_VALUE(fmi3Discard) SAME_VALUE(fmi3Error) SAME_VALUE(fmi3Fatal)
SAME_VALUE(fmi3Independent) SAME_VALUE(fmi3Constant) SAME_VALUE(fmi3Fixed) SAME_VALUE(fmi3Tunable)
SAME_VALUE(fmi3Discrete) SAME_VALUE(fmi3Dependent) SAME_VALUE(fmi3IntervalNotYetKnown)
SAME_VALUE(fmi3IntervalUnchanged) SAME_VALUE(fmi3IntervalChanged)

#define SAME_SIZE(t) _Static_assert(sizeof(ours_##t) == sizeof(t), "the size of " #t " differs");
SAME_SIZE(fmi3Status) SAME_SIZE(fmi3DependencyKind) SAME_SIZE(fmi3IntervalQualifier)

/* The callbacks without an fmi3Status are the standard's types; fmi3LogMessageCallback names
 * ours_fmi3Status here, which the assertions above compare with the standard's. */
#define SAME_CALLBACK(t) _Static_assert(_Generic((ours_##t)0, t: 1, default: 0), #t " differs from the standard's");
SAME_CALLBACK(fmi3ClockUpdateCallback) SAME_CALLBACK(fmi3IntermediateUpdateCallback)
SAME_CALLBACK(fmi3LockPreemptionCallback) SAME_CALLBACK(fmi3UnlockPreemptionCallback)

int main(void) { return check_fmi3GetFloat64 != 0 ? 0 : 1; }
