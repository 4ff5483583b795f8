//! The real `tessel` binary as a subprocess: a server on a free loopback port, and the command
//! line.

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

pub const BIN: &str = env!("CARGO_BIN_EXE_tessel");

/// The repository's `fixtures/` folder.
pub fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures")
}

/// A command for the binary with no `TESSEL_*` or `RUST_LOG` settings from the caller's
/// environment.
pub fn tessel() -> Command {
    without_settings(Command::new(BIN))
}

fn without_settings(mut c: Command) -> Command {
    for (k, _) in std::env::vars_os() {
        if let Some(k) = k.to_str()
            && (k.starts_with("TESSEL_") || k == "RUST_LOG")
        {
            c.env_remove(k);
        }
    }
    c
}

/// `tessel serve --addr 127.0.0.1:0 ARGS...`, its URL read from the line it prints.
pub struct Server {
    pub child: Child,
    pub url: String,
    /// Everything it wrote to stderr so far (the request log).
    pub stderr: Arc<Mutex<Vec<u8>>>,
}

impl Server {
    pub fn start(args: &[&str]) -> Server {
        Server::start_with_env(args, &[])
    }

    /// The same with `TESSEL_*` settings in its environment.
    pub fn start_with_env(args: &[&str], env: &[(&str, &str)]) -> Server {
        let mut c = tessel();
        c.args(["serve", "--addr", "127.0.0.1:0"]).args(args).envs(env.iter().copied());
        Server::spawn(c)
    }

    /// The same under an open-files limit of `nofile` (soft and hard, set by the shell's
    /// `ulimit -n` before it runs the binary).
    pub fn start_with_nofile(nofile: u32, args: &[&str]) -> Server {
        let mut sh = without_settings(Command::new("sh"));
        sh.arg("-c").arg(format!("ulimit -n {nofile} && exec \"$0\" \"$@\"")).arg(BIN);
        sh.args(["serve", "--addr", "127.0.0.1:0"]).args(args);
        Server::spawn(sh)
    }

    fn spawn(mut c: Command) -> Server {
        let mut child = c
            .env("TESSEL_LOG", "info")
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("the tessel binary starts");
        let stderr = Arc::new(Mutex::new(Vec::new()));
        let mut err = child.stderr.take().unwrap();
        let sink = stderr.clone();
        std::thread::spawn(move || {
            let mut buf = [0u8; 4096];
            while let Ok(n) = err.read(&mut buf) {
                if n == 0 {
                    break;
                }
                sink.lock().unwrap().extend_from_slice(&buf[..n]);
            }
        });
        let (tx, rx) = std::sync::mpsc::channel();
        let out = child.stdout.take().unwrap();
        std::thread::spawn(move || {
            let mut lines = BufReader::new(out).lines();
            for line in lines.by_ref().map_while(Result::ok) {
                if let Some(at) = line.find("http://") {
                    let _ = tx.send(line[at..].trim().to_owned());
                    break;
                }
            }
            // Keep reading so the server never blocks on a full pipe.
            for _ in lines {}
        });
        let url = rx.recv_timeout(Duration::from_secs(30)).unwrap_or_else(|_| {
            let _ = child.kill();
            panic!("the server printed no URL; stderr: {}", String::from_utf8_lossy(&stderr.lock().unwrap()))
        });
        Server { child, url, stderr }
    }

    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Sends SIGTERM.
    pub fn terminate(&self) {
        let ok = Command::new("kill").args(["-TERM", &self.pid().to_string()]).status().expect("kill runs");
        assert!(ok.success());
    }

    /// Waits for the process to exit, at most `limit`.
    pub fn wait_exit(&mut self, limit: Duration) -> ExitStatus {
        let t = Instant::now();
        loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                return s;
            }
            assert!(t.elapsed() < limit, "the server did not exit within {limit:?}");
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    pub fn log(&self) -> String {
        String::from_utf8_lossy(&self.stderr.lock().unwrap()).into_owned()
    }

    /// The log once `lines` lines contain `needle` (the log is read from a pipe by another
    /// thread, so the last lines may lag the answers a little).
    pub fn log_with(&self, needle: &str, lines: usize) -> String {
        let t = Instant::now();
        loop {
            let log = self.log();
            if log.lines().filter(|l| l.contains(needle)).count() >= lines
                || t.elapsed() > Duration::from_secs(10)
            {
                return log;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// A value from `/proc/PID/status` in KiB (`VmHWM`: peak RSS, `VmRSS`: now).
    pub fn proc_status_kib(&self, field: &str) -> Option<u64> {
        let text = std::fs::read_to_string(format!("/proc/{}/status", self.pid())).ok()?;
        let line = text.lines().find(|l| l.starts_with(&format!("{field}:")))?;
        line.split_whitespace().nth(1)?.parse().ok()
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        if self.child.try_wait().ok().flatten().is_none() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// A blocking HTTP client that reports every status (no error for 4xx/5xx).
pub fn agent() -> ureq::Agent {
    ureq::Agent::config_builder()
        .http_status_as_error(false)
        .timeout_global(Some(Duration::from_secs(120)))
        .build()
        .into()
}

/// An answer: status, content type, body.
pub struct Answer {
    pub status: u16,
    pub content_type: String,
    pub body: Vec<u8>,
}

pub fn answer(mut resp: ureq::http::Response<ureq::Body>) -> Answer {
    let status = resp.status().as_u16();
    let content_type =
        resp.headers().get("content-type").and_then(|v| v.to_str().ok()).unwrap_or("").to_owned();
    let body = resp.body_mut().with_config().limit(512 << 20).read_to_vec().expect("the body reads");
    Answer { status, content_type, body }
}

/// A scratch folder, removed on drop.
pub struct Scratch(pub PathBuf);

impl Scratch {
    pub fn new(name: &str) -> Scratch {
        let p = std::env::temp_dir().join(format!("tessel-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        Scratch(p)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// `tessel render SCENE -o OUT [ARGS...]`, which must succeed.
pub fn cli_render(scene: &Path, out: &Path, args: &[&str]) {
    let o = tessel().arg("render").arg(scene).arg("-o").arg(out).args(args).output().unwrap();
    assert!(o.status.success(), "tessel render failed: {}", String::from_utf8_lossy(&o.stderr));
}
