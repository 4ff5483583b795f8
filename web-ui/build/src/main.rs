//! `tessel-preview-build`: builds the egui preview for the browser into `web-ui/dist/`.
//!
//! 1. makes sure the `wasm32-unknown-unknown` target is installed (`rustup target add` if not);
//! 2. `cargo build --release --target wasm32-unknown-unknown -p tessel-preview --bin tessel-preview`
//!    (in the same `CARGO_TARGET_DIR` this builder runs under);
//! 3. runs wasm-bindgen on it through the `wasm-bindgen-cli-support` crate, whose version is
//!    pinned to the `wasm-bindgen` crate of Cargo.lock (a test below checks they agree), so no
//!    `wasm-bindgen` binary is installed;
//! 4. writes `index.html` and `preview/tessel_preview{.js,_bg.wasm}` into a fresh folder and
//!    swaps it in for the old `dist/` at once, so a service serving the old one never sees half
//!    a build.
//!
//! The service's run command (`cargo run --release`, the `tessel` binary without a subcommand)
//! runs this in the background with its own target dir; `tessel serve` serves whatever
//! `dist/` holds. Usage: `tessel-preview-build [--out DIR] [--dev]`.

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};
use std::time::Instant;

const TARGET: &str = "wasm32-unknown-unknown";

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("tessel-preview-build: {e}");
            ExitCode::FAILURE
        }
    }
}

/// The workspace root (this crate is `web-ui/build`).
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").canonicalize().unwrap_or_else(|_| PathBuf::from("."))
}

fn run() -> Result<(), String> {
    let started = Instant::now();
    let root = root();
    let mut out = root.join("web-ui/dist");
    let mut release = true;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--out" => out = PathBuf::from(args.next().ok_or("--out needs a folder")?),
            "--dev" => release = false,
            "-h" | "--help" => {
                println!(
                    "tessel-preview-build [--out DIR] [--dev]: builds the preview into DIR (web-ui/dist)"
                );
                return Ok(());
            }
            other => return Err(format!("unknown argument {other:?} (try --help)")),
        }
    }
    ensure_target()?;
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_owned());
    let target_dir =
        std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from).unwrap_or_else(|| root.join("target"));
    let profile = if release { "release" } else { "debug" };
    println!(
        "tessel-preview-build: building the preview for {TARGET} ({profile}) in {}",
        target_dir.display()
    );
    let mut build = Command::new(&cargo);
    build
        .current_dir(&root)
        .args(["build", "--target", TARGET, "-p", "tessel-preview", "--bin", "tessel-preview"])
        .env("CARGO_TARGET_DIR", &target_dir)
        // Debug info would only be stripped again by wasm-bindgen.
        .env("CARGO_PROFILE_RELEASE_DEBUG", "false")
        .env("CARGO_PROFILE_DEV_DEBUG", "false");
    if release {
        build.arg("--release");
    }
    let status = build.status().map_err(|e| format!("cannot run {cargo}: {e}"))?;
    if !status.success() {
        return Err(format!("the wasm build failed ({status}); see the compiler's messages above"));
    }
    let wasm = target_dir.join(TARGET).join(profile).join("tessel-preview.wasm");
    let tmp = out.with_extension("tmp");
    let _ = std::fs::remove_dir_all(&tmp);
    let assets = tmp.join("preview");
    std::fs::create_dir_all(&assets).map_err(|e| format!("{}: {e}", assets.display()))?;
    let mut bindgen = wasm_bindgen_cli_support::Bindgen::new();
    bindgen
        .input_path(&wasm)
        .out_name("tessel_preview")
        .web(true)
        .map_err(|e| format!("wasm-bindgen: {e}"))?
        .typescript(false)
        .debug(!release);
    bindgen.generate(&assets).map_err(|e| format!("wasm-bindgen on {}: {e:#}", wasm.display()))?;
    let index = root.join("web-ui/index.html");
    std::fs::copy(&index, tmp.join("index.html")).map_err(|e| format!("{}: {e}", index.display()))?;
    swap_in(&tmp, &out)?;
    let size = std::fs::metadata(out.join("preview/tessel_preview_bg.wasm")).map(|m| m.len()).unwrap_or(0);
    println!(
        "tessel-preview-build: wrote {} ({:.1} MiB of wasm) in {:.1} s",
        out.display(),
        size as f64 / (1024.0 * 1024.0),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Replaces `out` by `tmp` (the old folder is moved aside first, then removed).
fn swap_in(tmp: &Path, out: &Path) -> Result<(), String> {
    let old = out.with_extension("old");
    let _ = std::fs::remove_dir_all(&old);
    if out.exists() {
        std::fs::rename(out, &old).map_err(|e| format!("{}: {e}", out.display()))?;
    }
    std::fs::rename(tmp, out).map_err(|e| format!("{}: {e}", out.display()))?;
    let _ = std::fs::remove_dir_all(&old);
    Ok(())
}

/// Installs the wasm32 target through rustup when the toolchain lacks it.
fn ensure_target() -> Result<(), String> {
    if target_installed() {
        return Ok(());
    }
    println!("tessel-preview-build: adding the {TARGET} target (rustup target add {TARGET})");
    let status = Command::new("rustup").args(["target", "add", TARGET]).status().map_err(|e| {
        format!("the {TARGET} target is missing and rustup cannot run ({e}); install the target")
    })?;
    if !status.success() || !target_installed() {
        return Err(format!("`rustup target add {TARGET}` failed ({status})"));
    }
    Ok(())
}

/// Whether the toolchain cargo uses has the wasm32 standard library.
fn target_installed() -> bool {
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".to_owned());
    Command::new(rustc)
        .args(["--print", "sysroot"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| {
            PathBuf::from(String::from_utf8_lossy(&o.stdout).trim())
                .join("lib/rustlib")
                .join(TARGET)
                .join("lib")
        })
        .is_some_and(|p| p.is_dir())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The version of package `name` in Cargo.lock (the only one, or the first).
    fn locked(lock: &str, name: &str) -> Option<String> {
        let header = format!("name = \"{name}\"\nversion = \"");
        let at = lock.find(&header)? + header.len();
        Some(lock[at..].split('"').next()?.to_owned())
    }

    #[test]
    fn the_bindgen_library_matches_the_wasm_bindgen_crate_in_cargo_lock() {
        let lock = std::fs::read_to_string(root().join("Cargo.lock")).unwrap();
        let crate_version = locked(&lock, "wasm-bindgen").expect("wasm-bindgen in Cargo.lock");
        let cli = locked(&lock, "wasm-bindgen-cli-support").expect("wasm-bindgen-cli-support in Cargo.lock");
        assert_eq!(
            crate_version, cli,
            "wasm-bindgen {crate_version} is used with wasm-bindgen-cli-support {cli}"
        );
        let manifests = [root().join("web-ui/Cargo.toml"), root().join("web-ui/build/Cargo.toml")];
        for m in manifests {
            let text = std::fs::read_to_string(&m).unwrap();
            assert!(text.contains(&format!("\"={crate_version}\"")), "{} pins another version", m.display());
        }
    }

    #[test]
    fn the_page_loads_the_files_the_build_writes() {
        let page = std::fs::read_to_string(root().join("web-ui/index.html")).unwrap();
        assert!(
            page.contains("./preview/tessel_preview.js") && page.contains("./preview/tessel_preview_bg.wasm")
        );
        assert!(page.contains("id=\"tessel_canvas\""), "the canvas main.rs starts on");
    }

    #[test]
    fn a_new_build_replaces_the_old_one_whole() {
        let base = std::env::temp_dir().join(format!("tessel-preview-build-test-{}", std::process::id()));
        let (tmp, out) = (base.join("dist.tmp"), base.join("dist"));
        std::fs::create_dir_all(&out).unwrap();
        std::fs::write(out.join("stale.js"), "old").unwrap();
        std::fs::create_dir_all(&tmp).unwrap();
        std::fs::write(tmp.join("index.html"), "new").unwrap();
        swap_in(&tmp, &out).unwrap();
        assert_eq!(std::fs::read_to_string(out.join("index.html")).unwrap(), "new");
        assert!(!out.join("stale.js").exists() && !tmp.exists() && !base.join("dist.old").exists());
        std::fs::remove_dir_all(&base).unwrap();
    }
}
