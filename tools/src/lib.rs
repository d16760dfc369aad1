//! The project's tools around the ancf-shell library, kept out of the shipped FMU binary: the
//! `.fmu` packager, the CSV writer of `run`, benchmarks (`ancf-shell bench`), the extremes
//! matrix (`ancf-shell extremes`) and the bodies of the cargo-fuzz targets (replayed on stable
//! by `tests/fuzz_corpus.rs`).

// The benchmark and matrix code indexes fixed-size arrays in lockstep, as the core does.
#![allow(clippy::needless_range_loop)]

pub mod bench;
pub mod bench_tables;
pub mod extremes;
#[doc(hidden)]
pub mod fuzzing;
pub mod output;
pub mod package;
pub mod summary;
