//! # tessel-server
//!
//! Tessel's command line (and, with the service issue, its HTTP service) as a library, so that
//! tests drive it in-process; `main.rs` is a thin entry point.

pub mod allocator;
pub mod cli;
pub mod defaults;
pub mod files;
pub mod http;
pub mod timings;
