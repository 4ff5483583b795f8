//! The command line (CONTRACT.md): `render`, `validate`, `schema`, `default-scene`.
//!
//! Exit codes: 0 ok, 1 bad input (the message names the field or file), 2 usage,
//! 3 a limit or the time budget was exceeded. Errors map to codes in [`exit_code`] only.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::{Parser, Subcommand};
use tessel_core::error::Error;
use tessel_core::output::encode;
use tessel_core::{Cancel, Limits, scene};

use crate::files::{load_assets, read_bounded};
use crate::timings::Timings;

pub use crate::defaults::{DEFAULT_ASSETS, DEFAULT_SCENE, default_assets};

#[derive(Parser)]
#[command(
    name = "tessel",
    version,
    about = "Tessel: a CPU render service for texture, bump, displacement, shadow and environment maps"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene to a PNG or EXR file.
    Render {
        /// The scene (JSON).
        scene: PathBuf,
        /// Folder where map and model names resolve (default: the scene's folder).
        #[arg(long)]
        maps: Option<PathBuf>,
        /// Output image (.png or .exr).
        #[arg(short = 'o', long = "output")]
        output: PathBuf,
        /// Also write every layer and its depth, and every shadow map, into this folder.
        #[arg(long)]
        outputs: Option<PathBuf>,
        /// Timed frames.
        #[arg(long, default_value_t = 1)]
        frames: u32,
        /// Untimed warm-up frames before the timed ones.
        #[arg(long, default_value_t = 0)]
        warm: u32,
        /// Write the timings (JSON) here.
        #[arg(long)]
        timings: Option<PathBuf>,
        /// Worker threads (default: one per core).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Check a scene and its maps; print every problem with its JSON pointer.
    Validate {
        /// The scene (JSON).
        scene: PathBuf,
        /// Folder where map and model names resolve (default: the scene's folder).
        #[arg(long)]
        maps: Option<PathBuf>,
    },
    /// Print the scene format's JSON Schema.
    Schema,
    /// Print the embedded default scene.
    DefaultScene,
    /// Serve the HTTP render service (CONTRACT.md) until SIGTERM or ctrl-c.
    Serve(ServeArgs),
}

/// `tessel serve`: every setting is a flag and a `TESSEL_*` environment variable (DEPLOY.md).
#[derive(clap::Args, Debug, Clone)]
pub struct ServeArgs {
    /// Address to listen on (port 0: any free port; the URL is printed).
    #[arg(long, env = "TESSEL_ADDR", default_value = "127.0.0.1:8080")]
    pub addr: std::net::SocketAddr,
    /// Renders that run at once [default: one per core].
    #[arg(long, env = "TESSEL_WORKERS")]
    pub workers: Option<usize>,
    /// Renders waiting beyond the running ones before the service answers 429.
    #[arg(long, env = "TESSEL_QUEUE", default_value_t = 16)]
    pub queue: usize,
    /// On SIGTERM/ctrl-c, seconds to keep accepting (answering 503) before closing the listener.
    #[arg(long, env = "TESSEL_DRAIN_SECS", default_value_t = 0)]
    pub drain_secs: u64,
    /// Time budget of one render, in seconds [default: 30].
    #[arg(long, env = "TESSEL_RENDER_TIME_SECS")]
    pub render_time_secs: Option<f64>,
    /// Largest request body in bytes [default: 67108864 = 64 MiB].
    #[arg(long, env = "TESSEL_MAX_BODY_BYTES")]
    pub max_body_bytes: Option<usize>,
    /// Largest multipart part (the scene or one upload) in bytes [default: 67108864].
    #[arg(long, env = "TESSEL_MAX_PART_BYTES")]
    pub max_part_bytes: Option<usize>,
    /// Most parts in a multipart body [default: 256].
    #[arg(long, env = "TESSEL_MAX_PARTS")]
    pub max_parts: Option<usize>,
    /// Bytes that all request bodies being received may hold at once; a body that does not fit
    /// is answered 503 [default: 536870912 = 512 MiB].
    #[arg(long, env = "TESSEL_RECEIVE_BUDGET_BYTES")]
    pub receive_budget_bytes: Option<u64>,
    /// Longest wait, in seconds, for a request body's next bytes, and the grace before its
    /// minimum rate applies [default: 10].
    #[arg(long, env = "TESSEL_BODY_TIMEOUT_SECS")]
    pub body_timeout_secs: Option<f64>,
    /// Least average rate of a request body, in bytes per second, after the body timeout
    /// (0: none) [default: 32768].
    #[arg(long, env = "TESSEL_BODY_MIN_RATE")]
    pub body_min_rate: Option<u64>,
    /// Seconds within which a request's line and headers must arrive, counted from the
    /// connection's opening or its previous answer [default: 10].
    #[arg(long, env = "TESSEL_HEADER_TIMEOUT_SECS")]
    pub header_timeout_secs: Option<f64>,
    /// Seconds a connection may stay open holding no request and sending nothing [default: 5].
    #[arg(long, env = "TESSEL_IDLE_TIMEOUT_SECS")]
    pub idle_timeout_secs: Option<f64>,
    /// Most client connections open at once; more wait in the listen backlog [default: 4096,
    /// fewer if the open-files limit is lower].
    #[arg(long, env = "TESSEL_MAX_CONNECTIONS")]
    pub max_connections: Option<usize>,
    /// Largest output width in pixels [default: 4096].
    #[arg(long, env = "TESSEL_MAX_WIDTH")]
    pub max_width: Option<u32>,
    /// Largest output height in pixels [default: 4096].
    #[arg(long, env = "TESSEL_MAX_HEIGHT")]
    pub max_height: Option<u32>,
    /// Most samples per pixel [default: 16].
    #[arg(long, env = "TESSEL_MAX_SAMPLES")]
    pub max_samples: Option<u32>,
    /// Largest decoded map side in texels [default: 8192].
    #[arg(long, env = "TESSEL_MAX_MAP_SIDE")]
    pub max_map_side: Option<u32>,
    /// Largest decoded map in bytes [default: 268435456 = 256 MiB].
    #[arg(long, env = "TESSEL_MAX_MAP_BYTES")]
    pub max_map_bytes: Option<u64>,
    /// Most triangles after tessellation [default: 8000000].
    #[arg(long, env = "TESSEL_MAX_TRIANGLES")]
    pub max_triangles: Option<u64>,
    /// Largest shadow map side [default: 8192].
    #[arg(long, env = "TESSEL_MAX_SHADOW_SIZE")]
    pub max_shadow_size: Option<u32>,
    /// Largest dynamic cube face side [default: 2048].
    #[arg(long, env = "TESSEL_MAX_CUBE_FACE")]
    pub max_cube_face: Option<u32>,
    /// Most layers [default: 32].
    #[arg(long, env = "TESSEL_MAX_LAYERS")]
    pub max_layers: Option<u32>,
    /// Deepest composite expression [default: 64].
    #[arg(long, env = "TESSEL_MAX_COMPOSITE_DEPTH")]
    pub max_composite_depth: Option<u32>,
}

/// `tessel serve`'s settings from the environment alone (the bare command).
#[derive(Parser)]
struct ServeFromEnv {
    #[command(flatten)]
    args: ServeArgs,
}

impl ServeArgs {
    /// The core's limits with every flag given applied.
    pub fn limits(&self) -> Result<Limits, Fail> {
        let d = Limits::default();
        let render_time = match self.render_time_secs {
            None => d.render_time,
            Some(s) if s.is_finite() && s > 0.0 && s <= 86_400.0 => std::time::Duration::from_secs_f64(s),
            Some(s) => return Err(Fail(2, format!("--render-time-secs {s}: must be in (0, 86400]"))),
        };
        Ok(Limits {
            max_width: self.max_width.unwrap_or(d.max_width),
            max_height: self.max_height.unwrap_or(d.max_height),
            max_samples: self.max_samples.unwrap_or(d.max_samples),
            max_map_side: self.max_map_side.unwrap_or(d.max_map_side),
            max_map_bytes: self.max_map_bytes.unwrap_or(d.max_map_bytes),
            max_triangles: self.max_triangles.unwrap_or(d.max_triangles),
            max_shadow_size: self.max_shadow_size.unwrap_or(d.max_shadow_size),
            max_cube_face: self.max_cube_face.unwrap_or(d.max_cube_face),
            max_layers: self.max_layers.unwrap_or(d.max_layers),
            max_composite_depth: self.max_composite_depth.unwrap_or(d.max_composite_depth),
            render_time,
        })
    }

    /// The limits on request bodies with every flag given applied.
    pub fn upload_limits(&self) -> Result<crate::http::UploadLimits, Fail> {
        let d = crate::http::UploadLimits::default();
        let rate = crate::http::intake::BodyRate {
            timeout: seconds("--body-timeout-secs", self.body_timeout_secs, d.body_rate.timeout)?,
            min_rate: self.body_min_rate.unwrap_or(d.body_rate.min_rate),
        };
        let max_body_bytes = self.max_body_bytes.unwrap_or(d.max_body_bytes);
        let receive_budget_bytes = self.receive_budget_bytes.unwrap_or(d.receive_budget_bytes);
        if receive_budget_bytes < max_body_bytes as u64 {
            return Err(Fail(
                2,
                format!(
                    "--receive-budget-bytes ({receive_budget_bytes}) must be at least --max-body-bytes \
                     ({max_body_bytes}), or a body of the largest size could never be received"
                ),
            ));
        }
        Ok(crate::http::UploadLimits {
            max_body_bytes,
            max_part_bytes: self.max_part_bytes.unwrap_or(d.max_part_bytes),
            max_parts: self.max_parts.unwrap_or(d.max_parts),
            receive_budget_bytes,
            body_rate: rate,
        })
    }

    /// The limits on connections with every flag given applied (the cap before the open-files
    /// limit is taken into account).
    pub fn connection_limits(&self) -> Result<crate::http::ConnectionLimits, Fail> {
        let d = crate::http::ConnectionLimits::default();
        let max_connections = self.max_connections.unwrap_or(d.max_connections);
        if max_connections == 0 {
            return Err(Fail(2, "--max-connections must be at least 1".to_owned()));
        }
        Ok(crate::http::ConnectionLimits {
            max_connections,
            header_timeout: seconds("--header-timeout-secs", self.header_timeout_secs, d.header_timeout)?,
            idle_timeout: seconds("--idle-timeout-secs", self.idle_timeout_secs, d.idle_timeout)?,
        })
    }
}

/// A duration flag in seconds: finite, above 0 and at most a day.
fn seconds(
    flag: &str,
    value: Option<f64>,
    default: std::time::Duration,
) -> Result<std::time::Duration, Fail> {
    match value {
        None => Ok(default),
        Some(s) if s.is_finite() && s > 0.0 && s <= 86_400.0 => Ok(std::time::Duration::from_secs_f64(s)),
        Some(s) => Err(Fail(2, format!("{flag} must be above 0 and at most 86400 seconds, got {s}"))),
    }
}

/// Logs to stderr; the filter is `TESSEL_LOG`, else `RUST_LOG`, else `info` (tracing's
/// `EnvFilter` syntax: `warn`, `tessel::request=info,warn`, ...).
pub fn init_logging() {
    use std::io::IsTerminal as _;
    let spec = std::env::var("TESSEL_LOG")
        .or_else(|_| std::env::var("RUST_LOG"))
        .unwrap_or_else(|_| "info".to_owned());
    let filter = tracing_subscriber::EnvFilter::try_new(&spec).unwrap_or_else(|e| {
        eprintln!("tessel: log filter {spec:?}: {e}; logging at info");
        tracing_subscriber::EnvFilter::new("info")
    });
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .try_init();
}

fn run_serve(args: ServeArgs) -> Result<(), Fail> {
    init_logging();
    crate::allocator::configure();
    let workers = args.workers.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if workers == 0 {
        return Err(Fail(2, "--workers must be at least 1".to_owned()));
    }
    let mut connections = args.connection_limits()?;
    connections.max_connections = crate::http::connections::raise_nofile(connections.max_connections);
    let state = crate::http::AppState::new(args.limits()?, workers, args.queue)
        .with_upload_limits(args.upload_limits()?)
        .with_connection_limits(connections)
        .with_drain(std::time::Duration::from_secs(args.drain_secs));
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .map_err(|e| Fail(70, format!("cannot start the runtime: {e}")))?;
    let addr = args.addr;
    rt.block_on(crate::http::serve(addr, state)).map_err(|e| Fail(1, format!("cannot serve on {addr}: {e}")))
}

/// A failure with its exit code.
pub struct Fail(pub i32, pub String);

impl From<Error> for Fail {
    fn from(e: Error) -> Self {
        Fail(exit_code(&e), e.to_string())
    }
}

/// The one mapping from core errors to exit codes.
pub fn exit_code(e: &Error) -> i32 {
    match e {
        Error::Limit { .. } | Error::Cancelled(_) => 3,
        Error::Decode { kind: tessel_core::error::DecodeErrorKind::TooLarge, .. } => 3,
        Error::Internal(_) => 70,
        _ => 1,
    }
}

/// Runs the command line on the process's arguments; returns the exit code.
pub fn main() -> i32 {
    run(std::env::args_os())
}

/// Runs the command line on `args` (the first is the program name); returns the exit code.
pub fn run<I, T>(args: I) -> i32
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return code;
        }
    };
    let result = match cli.command {
        // The README's run command: start building the preview (in the background; `/` serves
        // it once built), render the default scene once (a picture on disk, and a check that
        // rendering works here), then serve it.
        None => {
            crate::http::preview::build_in_background();
            render_default().and_then(|()| match ServeFromEnv::try_parse_from(["tessel"]) {
                Ok(s) => run_serve(s.args),
                Err(e) => Err(Fail(2, format!("the environment: {e}"))),
            })
        }
        Some(Command::Render { scene, maps, output, outputs, frames, warm, timings, threads }) => run_render(
            &scene,
            maps.as_deref(),
            &output,
            outputs.as_deref(),
            frames,
            warm,
            timings.as_deref(),
            threads,
        ),
        Some(Command::Validate { scene, maps }) => run_validate(&scene, maps.as_deref()),
        Some(Command::Schema) => {
            println!("{}", serde_json::to_string_pretty(&scene::json_schema()).expect("schema serializes"));
            Ok(())
        }
        Some(Command::DefaultScene) => {
            print!("{DEFAULT_SCENE}");
            Ok(())
        }
        Some(Command::Serve(args)) => run_serve(args),
    };
    match result {
        Ok(()) => 0,
        Err(Fail(code, msg)) => {
            eprintln!("tessel: {msg}");
            code
        }
    }
}

fn maps_dir(scene: &Path, maps: Option<&Path>) -> PathBuf {
    maps.map(Path::to_path_buf)
        .unwrap_or_else(|| scene.parent().map(Path::to_path_buf).unwrap_or_else(|| PathBuf::from(".")))
}

/// Until the HTTP service lands, the bare command renders the default scene to a PNG.
fn render_default() -> Result<(), Fail> {
    let out = PathBuf::from("out/default.png");
    std::fs::create_dir_all("out").map_err(|e| Fail(1, format!("out/: {e}")))?;
    let scene = scene::parse(DEFAULT_SCENE.as_bytes())?;
    let assets = default_assets();
    let t = Instant::now();
    let frame =
        tessel_core::render_scene(DEFAULT_SCENE.as_bytes(), &assets, &Limits::default(), &Cancel::new())?;
    write_image(&out, &frame.image, prepared_encoding(&scene))?;
    println!(
        "rendered the default scene ({}x{}) in {:.0} ms: {}",
        frame.image.width,
        frame.image.height,
        t.elapsed().as_secs_f64() * 1e3,
        std::fs::canonicalize(&out).unwrap_or(out).display()
    );
    Ok(())
}

fn prepared_encoding(scene: &scene::Scene) -> encode::Encoding8 {
    match scene.image.encoding {
        scene::Encoding::Srgb => encode::Encoding8::Srgb,
        scene::Encoding::Linear => encode::Encoding8::Linear,
    }
}

fn write_image(path: &Path, img: &tessel_core::image::RgbaImage, enc: encode::Encoding8) -> Result<(), Fail> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    let bytes = match ext.as_str() {
        "png" => encode::png(img, enc)?,
        "exr" => encode::exr(img)?,
        _ => return Err(Fail(2, format!("{}: the output must end in .png or .exr", path.display()))),
    };
    std::fs::write(path, bytes).map_err(|e| Fail(1, format!("{}: {e}", path.display())))
}

#[allow(clippy::too_many_arguments)]
fn run_render(
    scene_path: &Path,
    maps: Option<&Path>,
    output: &Path,
    outputs: Option<&Path>,
    frames: u32,
    warm: u32,
    timings: Option<&Path>,
    threads: Option<usize>,
) -> Result<(), Fail> {
    if let Some(n) = threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build_global()
            .map_err(|e| Fail(2, format!("--threads: {e}")))?;
    }
    let limits = Limits::default();
    let json = read_bounded(scene_path).map_err(|m| Fail(1, m))?;
    let scene = scene::parse_with(&json, &limits)?;
    let assets = load_assets(&scene, &maps_dir(scene_path, maps)).map_err(|m| Fail(1, m))?;
    let prepared = tessel_core::prepare(&scene, &assets, &limits)?;
    for w in &prepared.warnings {
        eprintln!("tessel: warning: {w}");
    }
    let frames = frames.max(1);
    let keep = tessel_core::Outputs { layers: outputs.is_some() };
    // Each frame hands its buffers back for the next one to render into, as a framebuffer
    // is reused (llvmpipe's peer does the same).
    for _ in 0..warm {
        let frame = tessel_core::render_with(
            &prepared,
            &Cancel::with_deadline(Instant::now() + limits.render_time),
            keep,
        )?;
        prepared.recycle(frame);
    }
    let mut times = Vec::with_capacity(frames as usize);
    let mut passes = Vec::with_capacity(frames as usize);
    let mut last = None;
    for _ in 0..frames {
        let cancel = Cancel::with_deadline(Instant::now() + limits.render_time);
        let t = Instant::now();
        let frame = tessel_core::render_with(&prepared, &cancel, keep)?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
        passes.push(frame.passes.clone());
        if let Some(previous) = last.replace(frame) {
            prepared.recycle(previous);
        }
    }
    let frame = last.expect("one frame");
    write_image(output, &frame.image, prepared.encoding)?;
    if let Some(dir) = outputs {
        std::fs::create_dir_all(dir).map_err(|e| Fail(1, format!("{}: {e}", dir.display())))?;
        for l in &frame.layers {
            write_image(&dir.join(format!("layer_{}.png", l.name)), &l.color, prepared.encoding)?;
            let d = encode::depth_exr(&l.depth)?;
            let p = dir.join(format!("depth_{}.exr", l.name));
            std::fs::write(&p, d).map_err(|e| Fail(1, format!("{}: {e}", p.display())))?;
        }
        for s in &frame.shadow_maps {
            let d = encode::depth_exr(&s.depth)?;
            let p = dir.join(format!("shadow_{}.exr", s.name.replace(':', "_")));
            std::fs::write(&p, d).map_err(|e| Fail(1, format!("{}: {e}", p.display())))?;
        }
    }
    if let Some(path) = timings {
        let t = Timings::new(times, &passes, &frame);
        let json = serde_json::to_string_pretty(&t).expect("timings serialize");
        std::fs::write(path, json).map_err(|e| Fail(1, format!("{}: {e}", path.display())))?;
    }
    Ok(())
}

fn run_validate(scene_path: &Path, maps: Option<&Path>) -> Result<(), Fail> {
    let limits = Limits::default();
    let json = read_bounded(scene_path).map_err(|m| Fail(1, m))?;
    let scene = scene::parse_unvalidated(&json)?;
    let assets = load_assets(&scene, &maps_dir(scene_path, maps)).map_err(|m| Fail(1, m))?;
    let mut problems = tessel_core::passes::prepare::problems(&scene, &assets, &limits);
    if problems.is_empty() {
        // Decode what the scene uses (glTF models): a broken upload is a problem too.
        match tessel_core::prepare(&scene, &assets, &limits) {
            // Not problems: the scene renders, but a model not as its file intends.
            Ok(p) => p.warnings.iter().for_each(|w| eprintln!("tessel: warning: {w}")),
            Err(e) => problems.push(e),
        }
    }
    if problems.is_empty() {
        println!("ok");
        return Ok(());
    }
    for p in &problems {
        println!("{}\t{}", p.pointer().unwrap_or(""), p);
    }
    let code = problems.iter().map(exit_code).max().unwrap_or(1).min(3);
    Err(Fail(code, format!("{} problem(s)", problems.len())))
}
