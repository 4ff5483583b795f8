//! # The preview at `/`
//!
//! `GET /` serves the egui preview (wasm) built by `web-ui/build` into `web-ui/dist/`
//! (`TESSEL_PREVIEW_DIR` picks another folder): its `index.html`, and its files under
//! `/preview/{file}`. The files are read at each request, so a rebuilt preview is served without
//! a restart (the builder swaps the new folder in whole).
//!
//! Without a build, `/` is the page `index.html` beside this file: it says why there is no
//! preview (building, failed with the build's last lines, or never built) and meanwhile renders
//! the default scene through the API; while a build runs it reloads itself when the build is done
//! (it polls `GET /preview/status`).
//!
//! The README's run command (`tessel` without a subcommand) calls [`build_in_background`]
//! before it serves: `cargo run --release -p tessel-preview-build` with a target dir of its own
//! (`<target>/preview`, beside the running binary's, so the two cargo runs never wait on each
//! other's lock), its output in `<target>/preview/build.log`. The service serves at once; the
//! preview appears at `/` when the build is done (seconds when nothing changed).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::time::Instant;

use axum::Router;
use axum::extract::Path as UrlPath;
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::routing::get;

use super::problem::Problem;

/// Where the preview's build stands in this process.
#[derive(Clone, Debug)]
enum Build {
    /// No build was started by this process.
    NotStarted,
    /// `cargo run -p tessel-preview-build` is running.
    Running { since: Instant, log: PathBuf },
    /// It failed: why, with the log's last lines.
    Failed { why: String },
    /// It finished.
    Done { seconds: f64 },
}

static BUILD: Mutex<Build> = Mutex::new(Build::NotStarted);

fn build_state() -> Build {
    BUILD.lock().map(|b| b.clone()).unwrap_or(Build::NotStarted)
}

fn set_build(b: Build) {
    if let Ok(mut s) = BUILD.lock() {
        *s = b;
    }
}

/// The workspace this binary was built from.
fn source_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The folder the preview is served from: `TESSEL_PREVIEW_DIR`, or `web-ui/dist` of the source.
pub fn dist_dir() -> PathBuf {
    match std::env::var_os("TESSEL_PREVIEW_DIR") {
        Some(d) if !d.is_empty() => PathBuf::from(d),
        _ => source_root().join("web-ui/dist"),
    }
}

/// The preview's routes (merged into [`super::app`]).
pub fn routes<S: Clone + Send + Sync + 'static>() -> Router<S> {
    Router::new()
        .route("/", get(index))
        .route("/preview/status", get(status))
        .route("/preview/{file}", get(asset))
}

/// Reads a file off the async workers.
async fn read(path: PathBuf) -> std::io::Result<Vec<u8>> {
    tokio::task::spawn_blocking(move || std::fs::read(path))
        .await
        .unwrap_or_else(|e| Err(std::io::Error::other(e)))
}

fn no_cache(mut r: Response) -> Response {
    r.headers_mut().insert(header::CACHE_CONTROL, HeaderValue::from_static("no-cache"));
    r
}

async fn index() -> Response {
    let dir = dist_dir();
    let has_wasm = built(&dir);
    if has_wasm && let Ok(html) = read(dir.join("index.html")).await {
        return no_cache(
            ([(header::CONTENT_TYPE, HeaderValue::from_static("text/html; charset=utf-8"))], html)
                .into_response(),
        );
    }
    let (_, why) = describe(&build_state(), false, &dir);
    let html = include_str!("index.html").replace("<!--PREVIEW-STATUS-->", &escape(&why));
    no_cache(
        ([(header::CONTENT_TYPE, HeaderValue::from_static("text/html; charset=utf-8"))], html)
            .into_response(),
    )
}

/// Whether `dir` holds a built preview (its page and its wasm).
fn built(dir: &Path) -> bool {
    dir.join("index.html").is_file() && dir.join("preview/tessel_preview_bg.wasm").is_file()
}

/// The build's state word and a sentence for people; `built` says whether `dir` holds a preview.
fn describe(b: &Build, built: bool, dir: &Path) -> (&'static str, String) {
    match b {
        _ if built && !matches!(b, Build::Running { .. }) => ("ready", "The preview is built.".to_owned()),
        Build::Running { since, log } => (
            if built { "ready" } else { "building" },
            format!(
                "The egui preview is being built (for {:.0} s so far; log: {}). This page reloads itself when it is ready.",
                since.elapsed().as_secs_f64(),
                log.display()
            ),
        ),
        Build::Failed { why } => {
            ("failed", format!("The preview's build failed, so this page stands in for it. {why}"))
        }
        Build::Done { seconds } => (
            "failed",
            format!(
                "The preview's build finished in {seconds:.0} s but {} has no preview in it.",
                dir.display()
            ),
        ),
        Build::NotStarted => (
            "missing",
            format!(
                "The egui preview is not built ({} has none). `cargo run --release` builds it before serving, \
                 or build it with `cargo run --release -p tessel-preview-build`.",
                dir.display()
            ),
        ),
    }
}

async fn status() -> Response {
    let dir = dist_dir();
    let (state, detail) = describe(&build_state(), built(&dir), &dir);
    let body = serde_json::json!({ "state": state, "detail": detail });
    no_cache(
        ([(header::CONTENT_TYPE, HeaderValue::from_static("application/json"))], body.to_string())
            .into_response(),
    )
}

async fn asset(UrlPath(file): UrlPath<String>) -> Result<Response, Problem> {
    let not_found =
        || Problem::new(StatusCode::NOT_FOUND, "Not found", format!("the preview has no file {file:?}"));
    if !safe_name(&file) {
        return Err(not_found());
    }
    let bytes = read(dist_dir().join("preview").join(&file)).await.map_err(|_| not_found())?;
    let ct = match file.rsplit('.').next() {
        Some("js") => "text/javascript; charset=utf-8",
        Some("wasm") => "application/wasm",
        Some("html") => "text/html; charset=utf-8",
        Some("css") => "text/css",
        _ => "application/octet-stream",
    };
    Ok(no_cache(([(header::CONTENT_TYPE, HeaderValue::from_static(ct))], bytes).into_response()))
}

/// A plain file name: no folder, no dot file, nothing to escape the preview's folder with.
fn safe_name(file: &str) -> bool {
    !file.is_empty()
        && !file.starts_with('.')
        && file.bytes().all(|c| c.is_ascii_alphanumeric() || matches!(c, b'_' | b'-' | b'.'))
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// The target dir for the preview's build: `TESSEL_PREVIEW_TARGET_DIR`, or `preview/` inside the
/// target dir this binary was built in (`<target>/release/tessel`), or `target/preview`.
fn preview_target_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("TESSEL_PREVIEW_TARGET_DIR").filter(|d| !d.is_empty()) {
        return PathBuf::from(d);
    }
    let exe = std::env::current_exe().ok();
    let profile_dir = exe.as_deref().and_then(Path::parent);
    match profile_dir.and_then(|p| Some((p.file_name()?.to_str()?, p.parent()?))) {
        Some(("release" | "debug", target)) => target.join("preview"),
        _ => source_root().join("target/preview"),
    }
}

/// Starts building the preview (`cargo run --release -p tessel-preview-build`) on a thread, unless
/// `TESSEL_PREVIEW_BUILD=0`; `/` serves the preview once it is built, and says why not until
/// then. Prints one line now and one when the build ends.
pub fn build_in_background() {
    if std::env::var("TESSEL_PREVIEW_BUILD").is_ok_and(|v| v == "0") {
        return;
    }
    let root = source_root();
    if !root.join("web-ui/build/Cargo.toml").is_file() {
        set_build(Build::Failed {
            why: format!(
                "The preview's sources ({}) are not on this machine.",
                root.join("web-ui").display()
            ),
        });
        return;
    }
    let target = preview_target_dir();
    let log = target.join("build.log");
    let started = Instant::now();
    let spawned = std::fs::create_dir_all(&target)
        .and_then(|()| std::fs::File::create(&log))
        .and_then(|f| Ok((f.try_clone()?, f)))
        .and_then(|(out, err)| {
            let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
            Command::new(cargo)
                .current_dir(&root)
                .args(["run", "--release", "-p", "tessel-preview-build", "--"])
                .arg("--out")
                .arg(dist_dir())
                .env("CARGO_TARGET_DIR", &target)
                .stdin(Stdio::null())
                .stdout(out)
                .stderr(err)
                .spawn()
        });
    let mut child = match spawned {
        Ok(c) => c,
        Err(e) => {
            set_build(Build::Failed { why: format!("cargo could not be started ({e}).") });
            eprintln!("tessel: cannot build the preview: {e}");
            return;
        }
    };
    println!(
        "tessel: building the preview in the background (log: {}); / shows it when it is ready",
        log.display()
    );
    set_build(Build::Running { since: started, log: log.clone() });
    std::thread::spawn(move || {
        let status = child.wait();
        let seconds = started.elapsed().as_secs_f64();
        match status {
            Ok(s) if s.success() => {
                println!("tessel: the preview is built ({seconds:.0} s) and served at /");
                set_build(Build::Done { seconds });
            }
            other => {
                let why = match other {
                    Ok(s) => format!("`cargo run --release -p tessel-preview-build` exited with {s}"),
                    Err(e) => format!("waiting for the build: {e}"),
                };
                let tail = std::fs::read_to_string(&log).unwrap_or_default();
                let lines: Vec<&str> = tail.lines().collect();
                let last = lines[lines.len().saturating_sub(20)..].join("\n");
                eprintln!("tessel: the preview's build failed ({why}); see {}", log.display());
                set_build(Build::Failed {
                    why: format!("{why}. The build's last lines ({}):\n{last}", log.display()),
                });
            }
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fallback_page_says_why() {
        let dir = Path::new("/nowhere/dist");
        let failed = Build::Failed { why: "error[E0308]: <mismatched> & \"types\"".into() };
        let (state, why) = describe(&failed, false, dir);
        assert_eq!(state, "failed");
        assert!(escape(&why).contains("error[E0308]: &lt;mismatched&gt; &amp; &quot;types&quot;"), "{why}");
        let (state, why) = describe(&Build::NotStarted, false, dir);
        assert_eq!(state, "missing");
        assert!(why.contains("/nowhere/dist") && why.contains("cargo run --release"));
        let running = Build::Running { since: Instant::now(), log: "/t/build.log".into() };
        assert_eq!(describe(&running, false, dir).0, "building");
        // A rebuild over an existing preview keeps serving the old one.
        assert_eq!(describe(&running, true, dir).0, "ready");
        assert_eq!(describe(&failed, true, dir).0, "ready");
        assert!(include_str!("index.html").contains("<!--PREVIEW-STATUS-->"));
    }

    #[test]
    fn only_plain_file_names_are_served() {
        assert!(safe_name("tessel_preview_bg.wasm") && safe_name("tessel_preview.js"));
        for bad in ["", ".env", "../Cargo.toml", "a/b", "a\\b", "%2e%2e"] {
            assert!(!safe_name(bad), "{bad}");
        }
    }
}
