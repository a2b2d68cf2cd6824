//! The real binary: exit codes, messages, output formats, and never losing a user's file.

#[path = "../common/mod.rs"]
mod common;

mod cli;
mod dicom_cli;
mod export_cli;
mod outputs;
mod reconstruct_cli;
mod rename_cli;
mod segment_cli;
mod simvascular_cli;
