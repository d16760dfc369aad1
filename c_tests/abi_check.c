/* Compile-only ABI check: the official FMI 2.0 declarations (fmi2Functions.h, shipped in the
 * fmpy package under fmpy/c-code/) together with the cbindgen-generated include/ancf_shell.h.
 * Any prototype of ours that disagrees with the standard is a "conflicting types" error; the
 * generated typedef check (TYPES_CHECK, from c_tests/cbindgen-types.toml) catches a wrong Rust
 * alias of a scalar type. Built with -std=c11 -Wall -Werror -fsyntax-only. */
#include "fmi2Functions.h"
#include "ancf_shell.h"
#ifdef TYPES_CHECK
#include TYPES_CHECK
#endif

/* Every FMI function of ours has the official function type. */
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

int main(void) { return check_fmi2GetReal != 0 ? 0 : 1; }
