//! `ancf-shell package`: placeholder, replaced below.
pub fn cli(_args: &[String]) -> std::process::ExitCode { std::process::ExitCode::FAILURE }
