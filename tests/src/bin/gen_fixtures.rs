//! Writes the generated test and benchmark fixtures under `fixtures/`.
//!
//! Takes no input but the code that defines each fixture; gives the files, byte for byte
//! reproducible (no timestamps, no randomness). Today that is `bench/s4_mesh.glb`, the S4
//! benchmark mesh of SCENES.md (see `tessel_tests::glb::s4_mesh`).
//!
//! ```text
//! cargo run --release -p tessel-tests --bin gen_fixtures            # write them
//! cargo run --release -p tessel-tests --bin gen_fixtures -- --check # exit 1 if any is stale
//! ```
//!
//! `--out DIR` writes under DIR instead of the workspace's `fixtures/`.

use std::path::PathBuf;
use std::process::ExitCode;

/// One generated file: its path under `fixtures/` and how to make its bytes.
struct Fixture {
    path: &'static str,
    make: fn() -> Vec<u8>,
}

const FIXTURES: &[Fixture] = &[Fixture { path: "bench/s4_mesh.glb", make: tessel_tests::glb::s4_mesh_glb }];

fn main() -> ExitCode {
    let mut check = false;
    let mut out = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../fixtures"));
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--check" => check = true,
            "--out" => match args.next() {
                Some(dir) => out = PathBuf::from(dir),
                None => return usage("--out needs a directory"),
            },
            other => return usage(&format!("unknown argument {other:?}")),
        }
    }
    let mut stale = 0;
    for fixture in FIXTURES {
        let path = out.join(fixture.path);
        let bytes = (fixture.make)();
        if check {
            match std::fs::read(&path) {
                Ok(existing) if existing == bytes => println!("up to date  {}", path.display()),
                Ok(_) => {
                    println!("STALE       {}", path.display());
                    stale += 1;
                }
                Err(e) => {
                    println!("MISSING     {} ({e})", path.display());
                    stale += 1;
                }
            }
            continue;
        }
        let written = path
            .parent()
            .map_or(Ok(()), std::fs::create_dir_all)
            .and_then(|()| std::fs::write(&path, &bytes));
        match written {
            Ok(()) => println!("wrote {} ({} bytes)", path.display(), bytes.len()),
            Err(e) => {
                eprintln!("gen_fixtures: cannot write {}: {e}", path.display());
                return ExitCode::FAILURE;
            }
        }
    }
    if stale > 0 {
        eprintln!("gen_fixtures: {stale} fixture(s) stale or missing; run gen_fixtures to rewrite");
        return ExitCode::FAILURE;
    }
    ExitCode::SUCCESS
}

fn usage(problem: &str) -> ExitCode {
    eprintln!("gen_fixtures: {problem}\nusage: gen_fixtures [--check] [--out DIR]");
    ExitCode::from(2)
}
