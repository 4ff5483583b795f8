//! `tessel`: Tessel's command line. See CONTRACT.md.

fn main() {
    std::process::exit(tessel_server::cli::main());
}
