//! `tessel`: Tessel's command line (and, later, its HTTP service). See CONTRACT.md.

mod cli;
mod files;
mod timings;

fn main() {
    std::process::exit(cli::main());
}
