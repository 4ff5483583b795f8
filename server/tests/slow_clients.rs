//! Slow and silent clients against the real binary (loopback only, bounded): slow uploads, slow
//! request heads, connections that send nothing and idle keep-alives must not keep renders out,
//! are closed within their timeouts, and leave nothing behind (connections, the receive budget,
//! render slots). Also the cap on open connections, under a low open-files limit.
//!
//! The timeouts are short here (set by flags), and the counts are small; the same test with the
//! service's default timeouts and the counts of the issue that asked for it (40 slow uploads,
//! 120 slow or silent connections) is `figures_with_the_default_timeouts`, ignored by default:
//!
//! ```sh
//! cargo test --release -p tessel-server --test slow_clients -- --ignored --nocapture
//! ```

mod common;

use std::io::{Read, Write};
use std::net::TcpStream;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use common::binary::*;

/// The value of the sample `key` (`name{labels}` exactly as exposed) in a Prometheus text page.
fn sample(text: &str, key: &str) -> Option<f64> {
    text.lines().find_map(|l| l.strip_prefix(key)?.strip_prefix(' ')?.trim().parse().ok())
}

fn addr(server: &Server) -> String {
    server.url.trim_start_matches("http://").to_owned()
}

/// One request on a connection of its own (`Connection: close`), its status.
fn request(server: &Server, path: &str, body: Option<&str>) -> u16 {
    let url = format!("{}{path}", server.url);
    let r = match body {
        Some(b) => agent()
            .post(&url)
            .header("content-type", "application/json")
            .header("connection", "close")
            .send(b),
        None => agent().get(&url).header("connection", "close").call(),
    };
    r.map(|r| r.status().as_u16()).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn metrics(server: &Server) -> String {
    let mut r = agent().get(format!("{}/metrics", server.url)).header("connection", "close").call().unwrap();
    r.body_mut().read_to_string().unwrap()
}

/// A small scene that renders in a few milliseconds.
const SMALL: &str = r#"{ "image": { "width": 32, "height": 24 },
  "objects": [ { "mesh": { "sphere": { "radius": 1 } }, "transform": { "translate": [0, 0, -4] } } ] }"#;

/// What became of a slow connection: when the server closed it (from its opening), and the
/// first bytes it answered.
#[derive(Debug, Clone)]
struct Closed {
    after: Duration,
    answer: Vec<u8>,
}

/// The kinds of slow client.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    /// A render whose header says a body of `Content-Length` bytes, then a byte every `gap`.
    SlowUpload,
    /// A request head, a byte every `gap`.
    SlowHeader,
    /// Nothing at all.
    Silent,
    /// One `GET /healthz` answered, then nothing on the kept-alive connection.
    IdleKeepAlive,
}

/// Opens a slow client of `kind` and returns the thread that reports how it was closed (or
/// `None` if it was still open after `give_up`).
fn slow_client(addr: &str, kind: Kind, gap: Duration, give_up: Duration) -> JoinHandle<Option<Closed>> {
    let mut s = TcpStream::connect(addr).expect("connect");
    let opened = Instant::now();
    let mut reader = s.try_clone().unwrap();
    reader.set_read_timeout(Some(give_up)).unwrap();
    let head: Vec<u8> = match kind {
        Kind::SlowUpload => {
            b"POST /v1/render HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: 100000\r\n\r\n"
                .to_vec()
        }
        Kind::IdleKeepAlive => b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n".to_vec(),
        Kind::SlowHeader | Kind::Silent => Vec::new(),
    };
    s.write_all(&head).unwrap();
    let drip: Option<&'static [u8]> = match kind {
        Kind::SlowUpload => Some(b"                                                            "),
        Kind::SlowHeader => {
            Some(b"GET /healthz HTTP/1.1\r\nHost: x\r\nX-Slow: aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa")
        }
        _ => None,
    };
    if let Some(bytes) = drip {
        std::thread::spawn(move || {
            for b in bytes {
                if s.write_all(std::slice::from_ref(b)).is_err() {
                    return;
                }
                std::thread::sleep(gap);
            }
            // Keep the socket open (and silent) until the server closes it.
            std::thread::sleep(give_up);
        });
    } else {
        std::thread::spawn(move || {
            std::thread::sleep(give_up);
            drop(s);
        });
    }
    std::thread::spawn(move || {
        let (mut answer, mut buf) = (Vec::new(), [0u8; 1024]);
        let mut answered_at = None;
        loop {
            match reader.read(&mut buf) {
                Ok(0) => break,
                Ok(n) => {
                    answer.extend_from_slice(&buf[..n]);
                    // The idle keep-alive's answer is not its close.
                    answered_at.get_or_insert(opened.elapsed());
                }
                Err(e)
                    if e.kind() == std::io::ErrorKind::WouldBlock
                        || e.kind() == std::io::ErrorKind::TimedOut =>
                {
                    return None;
                }
                Err(_) => break,
            }
        }
        Some(Closed { after: opened.elapsed(), answer })
    })
}

/// How each client of each kind was closed (`None`: still open when the client gave up).
type Report = Vec<(Kind, Vec<Option<Closed>>)>;

/// Opens `n` clients of each kind, renders `SMALL` one after another while they drip, and
/// returns (renders answered 200, renders sent) and how each kind was closed.
fn siege(
    server: &Server,
    counts: &[(Kind, usize)],
    gap: Duration,
    give_up: Duration,
    render_for: Duration,
) -> ((usize, usize), Report) {
    let a = addr(server);
    let clients: Vec<(Kind, Vec<JoinHandle<Option<Closed>>>)> = counts
        .iter()
        .map(|&(kind, n)| (kind, (0..n).map(|_| slow_client(&a, kind, gap, give_up)).collect()))
        .collect();
    // Renders go on meanwhile, each on a connection of its own.
    let t = Instant::now();
    let (mut ok, mut sent) = (0, 0);
    while t.elapsed() < render_for {
        sent += 1;
        let status = request(server, "/v1/render", Some(SMALL));
        if status == 200 {
            ok += 1;
        } else {
            eprintln!("a render during the siege answered {status}");
        }
    }
    let closed = clients
        .into_iter()
        .map(|(kind, hs)| (kind, hs.into_iter().map(|h| h.join().unwrap()).collect()))
        .collect();
    ((ok, sent), closed)
}

/// Polls the metrics until every gauge of work in progress is back to its idle value.
fn wait_until_idle(server: &Server) -> String {
    let t = Instant::now();
    loop {
        let m = metrics(server);
        let idle = sample(&m, "tessel_connections_open") == Some(1.0)
            && sample(&m, "tessel_receiving_bytes") == Some(0.0)
            && sample(&m, "tessel_queue_depth") == Some(0.0)
            && sample(&m, "tessel_renders_running") == Some(0.0);
        if idle {
            return m;
        }
        assert!(t.elapsed() < Duration::from_secs(20), "the service never went back to idle:\n{m}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn timeouts(m: &str, kind: &str) -> f64 {
    sample(m, &format!(r#"tessel_timeouts_total{{kind="{kind}"}}"#)).unwrap_or_else(|| panic!("{kind}:\n{m}"))
}

#[test]
fn slow_uploads_and_slow_or_silent_clients_neither_starve_renders_nor_outstay_their_timeouts() {
    // One worker and one queue place: before bodies were read first, two slow uploads were
    // enough to answer every render 429.
    let server = Server::start(&[
        "--workers",
        "1",
        "--queue",
        "1",
        "--header-timeout-secs",
        "1.5",
        "--idle-timeout-secs",
        "1",
        "--body-timeout-secs",
        "1",
        "--body-min-rate",
        "1000",
    ]);
    let counts =
        [(Kind::SlowUpload, 12), (Kind::SlowHeader, 12), (Kind::Silent, 12), (Kind::IdleKeepAlive, 4)];
    let ((ok, sent), closed) = siege(
        &server,
        &counts,
        Duration::from_millis(250),
        Duration::from_secs(20),
        Duration::from_millis(1500),
    );
    assert!(sent >= 2, "renders sent during the siege: {sent}");
    assert_eq!(ok, sent, "every render during the siege answered 200");
    // The bounds: a timeout, plus slack for a loaded machine.
    let slack = Duration::from_secs(3);
    for (kind, results) in &closed {
        let (bound, min) = match kind {
            // The body's next byte is due within 1 s and 1000 B/s after that: 4 B/s is cut at 1 s.
            Kind::SlowUpload => (Duration::from_secs(1), Duration::from_millis(900)),
            // The head is due 1.5 s after the connection opened.
            Kind::SlowHeader => (Duration::from_millis(1500), Duration::from_millis(1400)),
            // Idle for 1 s (before the header timeout).
            Kind::Silent => (Duration::from_secs(1), Duration::from_millis(900)),
            Kind::IdleKeepAlive => (Duration::from_secs(1), Duration::from_millis(900)),
        };
        for (i, r) in results.iter().enumerate() {
            let c = r.as_ref().unwrap_or_else(|| panic!("{kind:?} #{i} was still open after 20 s"));
            assert!(c.after <= bound + slack && c.after >= min, "{kind:?} #{i} closed after {:?}", c.after);
            let text = String::from_utf8_lossy(&c.answer);
            match kind {
                Kind::SlowUpload => {
                    assert!(text.starts_with("HTTP/1.1 408"), "{kind:?} #{i}: {text}");
                    assert!(text.to_ascii_lowercase().contains("connection: close"), "{text}");
                    assert!(text.contains("application/problem+json"), "{text}");
                }
                Kind::IdleKeepAlive => assert!(text.starts_with("HTTP/1.1 200"), "{text}"),
                Kind::SlowHeader | Kind::Silent => assert!(text.is_empty(), "{kind:?} #{i}: {text}"),
            }
        }
    }
    // Nothing left behind: one open connection (the scrape's own), no bytes held, no slot.
    let m = wait_until_idle(&server);
    assert_eq!(timeouts(&m, "body"), 12.0, "{m}");
    assert_eq!(timeouts(&m, "header"), 12.0, "{m}");
    assert_eq!(timeouts(&m, "silent"), 12.0, "{m}");
    assert!(timeouts(&m, "idle") >= 4.0, "{m}");
    // And it still renders.
    assert_eq!(request(&server, "/v1/render", Some(SMALL)), 200);
    // Each slow upload's 408 is in the request log, as is each render.
    let log = server.log_with("status=408", 12);
    assert_eq!(
        log.lines().filter(|l| l.contains("route=/v1/render") && l.contains("status=408")).count(),
        12
    );
}

/// Writes a request head declaring `length` bytes of body and then sends `sent` of them,
/// returning the stream and the answer's first line (read within 10 s).
fn upload_head(addr: &str, length: usize, sent: usize) -> (TcpStream, String) {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    write!(s, "POST /v1/render HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: {length}\r\n\r\n")
        .unwrap();
    s.write_all(&vec![b' '; sent]).unwrap();
    let mut buf = [0u8; 512];
    let n = s.read(&mut buf).unwrap_or(0);
    let text = String::from_utf8_lossy(&buf[..n]).into_owned();
    (s, text.lines().next().unwrap_or("").to_owned())
}

#[test]
fn the_receive_budget_answers_503_at_once_and_gives_its_bytes_back() {
    let server = Server::start(&[
        "--receive-budget-bytes",
        "300000",
        "--max-body-bytes",
        "200000",
        "--body-timeout-secs",
        "30",
        "--body-min-rate",
        "0",
    ]);
    let a = addr(&server);
    // One upload declares 200 000 bytes and sends a few: it holds 200 000 of the 300 000.
    let mut holder = TcpStream::connect(&a).unwrap();
    write!(holder, "POST /v1/render HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: 200000\r\n\r\n  ")
        .unwrap();
    let t = Instant::now();
    loop {
        if sample(&metrics(&server), "tessel_receiving_bytes") == Some(200_000.0) {
            break;
        }
        assert!(t.elapsed() < Duration::from_secs(10), "the reservation never showed");
        std::thread::sleep(Duration::from_millis(20));
    }
    // Another of 150 000 does not fit: 503 with Retry-After, at once.
    let t = Instant::now();
    let (_s, line) = upload_head(&a, 150_000, 0);
    assert!(line.starts_with("HTTP/1.1 503"), "{line}");
    assert!(t.elapsed() < Duration::from_secs(3), "{:?}", t.elapsed());
    // One that fits is rendered meanwhile.
    assert_eq!(request(&server, "/v1/render", Some(SMALL)), 200);
    // Over the body limit: 413 before any byte is read.
    let (_s, line) = upload_head(&a, 250_000, 0);
    assert!(line.starts_with("HTTP/1.1 413"), "{line}");
    let m = metrics(&server);
    assert_eq!(sample(&m, r#"tessel_rejected_requests_total{reason="receive_budget"}"#), Some(1.0), "{m}");
    // The holder goes away: its bytes come back, and the upload of 150 000 fits.
    drop(holder);
    wait_until_idle(&server);
    let body = format!("{}{}", SMALL, " ".repeat(150_000 - SMALL.len()));
    assert_eq!(request(&server, "/v1/render", Some(&body)), 200);
}

#[test]
fn open_connections_stay_under_the_cap_that_the_open_files_limit_leaves() {
    // 100 descriptors, less the 64 kept for the rest: at most 36 connections, whatever the flag.
    let server = Server::start_with_nofile(100, &["--max-connections", "4096", "--idle-timeout-secs", "1"]);
    let log = server.log_with("connections at once", 1);
    assert!(log.contains("at most 36 connections at once"), "{log}");
    let m = metrics(&server);
    assert_eq!(sample(&m, "tessel_max_connections"), Some(36.0), "{m}");
    // 80 silent connections: 36 are taken, the rest wait in the backlog until those time out.
    let a = addr(&server);
    let silent: Vec<TcpStream> = (0..80).map(|_| TcpStream::connect(&a).unwrap()).collect();
    std::thread::sleep(Duration::from_millis(300));
    // A health check waits its turn and is answered.
    let t = Instant::now();
    assert_eq!(request(&server, "/healthz", None), 200);
    assert!(t.elapsed() < Duration::from_secs(15), "{:?}", t.elapsed());
    let m = metrics(&server);
    let open = sample(&m, "tessel_connections_open").unwrap();
    assert!(open <= 36.0, "{open} connections open:\n{m}");
    drop(silent);
    wait_until_idle(&server);
    assert!(!server.log().contains("Too many open files"), "{}", server.log());
}

/// The issue's figures with the default timeouts: 40 slow uploads and 120 slow or silent
/// connections (60 slow heads at a byte every 3 s, 60 that send nothing), plus 20 idle
/// keep-alives; renders are sent for 15 s meanwhile. Prints when each kind was closed and the
/// server's RSS before and after.
#[test]
#[ignore = "a measurement: about 20 s; run with --ignored --nocapture"]
fn figures_with_the_default_timeouts() {
    let server = Server::start(&["--workers", "2", "--queue", "16"]);
    std::thread::sleep(Duration::from_millis(200));
    let before = server.proc_status_kib("VmRSS").unwrap();
    let counts =
        [(Kind::SlowUpload, 40), (Kind::SlowHeader, 60), (Kind::Silent, 60), (Kind::IdleKeepAlive, 20)];
    let t = Instant::now();
    let ((ok, sent), closed) =
        siege(&server, &counts, Duration::from_secs(1), Duration::from_secs(90), Duration::from_secs(15));
    println!("slow clients: renders answered 200 during the siege: {ok} of {sent}");
    for (kind, results) in &closed {
        let mut after: Vec<f64> = results.iter().flatten().map(|c| c.after.as_secs_f64()).collect();
        after.sort_by(f64::total_cmp);
        let open = results.iter().filter(|r| r.is_none()).count();
        println!(
            "slow clients: {kind:?} x{}: closed after {:.2} to {:.2} s (median {:.2}); {open} still open at 90 s",
            results.len(),
            after.first().unwrap_or(&f64::NAN),
            after.last().unwrap_or(&f64::NAN),
            after.get(after.len() / 2).unwrap_or(&f64::NAN),
        );
    }
    let m = wait_until_idle(&server);
    for kind in ["body", "header", "silent", "idle"] {
        println!("slow clients: tessel_timeouts_total{{kind=\"{kind}\"}} {}", timeouts(&m, kind));
    }
    println!(
        "slow clients: RSS before {:.1} MiB, after {:.1} MiB, peak {:.1} MiB; {:.1} s in all",
        before as f64 / 1024.0,
        server.proc_status_kib("VmRSS").unwrap() as f64 / 1024.0,
        server.proc_status_kib("VmHWM").unwrap() as f64 / 1024.0,
        t.elapsed().as_secs_f64()
    );
    assert_eq!(ok, sent);
}

/// A render answering a float EXR of 2048² pixels of noise (64 MiB, beyond what the kernel's
/// socket buffers hold): the request's bytes, ready to write.
fn big_answer_request() -> Vec<u8> {
    let mut png = std::io::Cursor::new(Vec::new());
    let mut seed = 0x2545_f491_u32;
    image::RgbImage::from_fn(256, 256, |_, _| {
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 17;
            seed ^= seed << 5;
            (seed >> 24) as u8
        };
        image::Rgb([next(), next(), next()])
    })
    .write_to(&mut png, image::ImageFormat::Png)
    .unwrap();
    let scene = r#"{ "image": { "width": 2048, "height": 2048, "encoding": "linear" },
      "camera": { "eye": [0, 0, 1], "target": [0, 0, 0], "fov_y": 90 },
      "materials": { "m": { "unlit": true, "texture": { "map": "noise.png", "filter": "nearest" } } },
      "objects": [ { "mesh": { "plane": { "size": [4, 4] } }, "transform": { "rotate_x": 90 }, "material": "m" } ] }"#;
    let (ct, body) = common::multipart(&[("scene", scene.as_bytes()), ("noise.png", &png.into_inner())]);
    let mut req = format!(
        "POST /v1/render HTTP/1.1\r\nHost: x\r\nAccept: image/x-exr\r\nContent-Type: {ct}\r\nContent-Length: {}\r\n\r\n",
        body.len()
    )
    .into_bytes();
    req.extend_from_slice(&body);
    req
}

/// Sends `req` and reads the answer's head; returns the stream, the status line, the body's
/// declared length and the body bytes read with the head.
fn send_and_read_head(addr: &str, req: &[u8]) -> (TcpStream, String, usize, usize) {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    s.write_all(req).unwrap();
    let mut head = Vec::new();
    let mut buf = [0u8; 16 << 10];
    let end = loop {
        let n = s.read(&mut buf).unwrap();
        assert!(n > 0, "closed before the head: {}", String::from_utf8_lossy(&head));
        head.extend_from_slice(&buf[..n]);
        if let Some(at) = head.windows(4).position(|w| w == b"\r\n\r\n") {
            break at + 4;
        }
    };
    let text = String::from_utf8_lossy(&head[..end]).into_owned();
    let length = text
        .lines()
        .find_map(|l| {
            l.to_ascii_lowercase().strip_prefix("content-length:").map(|v| v.trim().parse().unwrap())
        })
        .expect("a content-length");
    (s, text.lines().next().unwrap().to_owned(), length, head.len() - end)
}

#[test]
fn a_slow_reader_gets_its_whole_answer_and_one_that_stops_reading_is_cut_at_the_idle_timeout() {
    let server = Server::start(&["--idle-timeout-secs", "1", "--header-timeout-secs", "2"]);
    let a = addr(&server);
    let req = big_answer_request();
    // Reads 2 MiB every 100 ms (20 MiB/s): slower than the service writes, never stalled 1 s.
    let (mut s, status, length, mut got) = send_and_read_head(&a, &req);
    assert!(status.starts_with("HTTP/1.1 200"), "{status}");
    assert!(length > 32 << 20, "the answer is {length} bytes: too small to fill the socket buffers");
    let mut buf = vec![0u8; 2 << 20];
    while got < length {
        std::thread::sleep(Duration::from_millis(100));
        let mut chunk = 0;
        while chunk < buf.len() && got < length {
            let want = (buf.len() - chunk).min(length - got);
            let n = s.read(&mut buf[..want]).unwrap();
            assert!(n > 0, "cut after {got} of {length} bytes");
            chunk += n;
            got += n;
        }
    }
    assert_eq!(got, length);
    // Stops reading after the head: once the socket buffers are full its answer stalls, and the
    // connection is closed about a second later.
    let (mut s, status, length, head_body) = send_and_read_head(&a, &req);
    assert!(status.starts_with("HTTP/1.1 200"), "{status}");
    std::thread::sleep(Duration::from_secs(6));
    let (mut got, t) = (head_body, Instant::now());
    loop {
        match s.read(&mut buf) {
            Ok(0) | Err(_) => break,
            Ok(n) => got += n,
        }
    }
    assert!(got < length, "the stalled reader got all {length} bytes");
    assert!(t.elapsed() < Duration::from_secs(5), "{:?}", t.elapsed());
    let m = wait_until_idle(&server);
    assert!(timeouts(&m, "idle") >= 1.0, "{m}");
}
