#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| ancf_shell_tools::fuzzing::scene(data));
