//! `plate`: the command-line front end (docs/interface.md §2).
//!
//! ```text
//! plate modes    [--config C.json] [--omega W]
//! plate simulate [--config C.json] [--scene S.json] --out out.csv [--outputs LIST]
//! plate campbell [--config C.json] --omega-max W --points N [--modes K]
//! plate fmu      [--config C.json] --out fmu/RotatingPlate.fmu
//! plate drive-fmu [--config drive.json] --out fmu/DriveMotor.fmu
//! plate recommend [--config C.json] [--scene S.json] [--target E] [--t-end T]
//!                 [--max-modes K] [--torque yes|no] [--levels L1,L2,..]
//!                 [--reference LEVEL] [--json out.json]
//! ```
//!
//! Exit status: 0 success (also when stdout is closed early, e.g. by
//! `head`), 2 usage, 3 configuration or scene document (invalid, or over
//! the cost budget of `src/cost.rs`), 4 numerical failure (assembly,
//! integration), 5 input/output.

use clap::{Args, Parser, Subcommand, ValueEnum};
use rotating_plate::config::{Config, Level};
use rotating_plate::cost;
use rotating_plate::fmu::plate::variables;
use rotating_plate::hub::Scene;
use rotating_plate::model::bounds::Bounds;
use rotating_plate::model::Plate;
use rotating_plate::simulation::Simulation;
use std::cell::Cell;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

const EXIT_CODES: &str = "Exit status: 0 success (also when the reader of stdout stops early), \
2 usage (unknown option, bad option value), 3 configuration or scene document (syntax, \
field values, over the cost budget), 4 numerical failure (assembly, integration), \
5 input/output (a file cannot be read or written).
A missing --config means the default configuration (the paper's plate).";

const EXIT_CODES_DRIVE: &str = "Exit status: 0 success, 2 usage, 3 drive parameters (syntax, \
unknown field, value out of range), 5 input/output (a file cannot be read or written, the \
shared library is missing). A missing --config means the default drive of docs/model.md §8.7.";

#[derive(Parser)]
#[command(
    name = "plate",
    version,
    about = "A thin elastic plate spun by a hub: frequencies, simulation, Campbell data, FMU packing, model choice",
    after_help = EXIT_CODES,
    arg_required_else_help = true,
    args_override_self = true
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Natural frequencies (rad/s) of the model linearised at hub speed W, as JSON on stdout
    #[command(after_help = EXIT_CODES, args_override_self = true)]
    Modes(ModesArgs),
    /// A run without FMI: CSV with t, omega, omega_dot and the FMU outputs at every dt_out
    #[command(after_help = EXIT_CODES, args_override_self = true)]
    Simulate(SimulateArgs),
    /// Campbell table on stdout (CSV): one row per hub speed and mode
    #[command(after_help = EXIT_CODES, args_override_self = true)]
    Campbell(CampbellArgs),
    /// Packs the FMU (FMI 2.0, Co-Simulation and Model Exchange) for a configuration
    #[command(after_help = EXIT_CODES, args_override_self = true)]
    Fmu(FmuArgs),
    /// Packs the DriveMotor FMU (DC motor + PI speed controller, FMI 2.0 Co-Simulation and Model Exchange)
    #[command(after_help = EXIT_CODES_DRIVE, args_override_self = true)]
    DriveFmu(DriveFmuArgs),
    /// Which level and transverse mode count a scene needs: errors against a reference, ranked by counted work
    #[command(after_help = EXIT_CODES, args_override_self = true)]
    Recommend(RecommendArgs),
}

#[derive(Args)]
struct ConfigArg {
    /// Configuration document (JSON, docs/interface.md §1); omitted: the default (the paper's plate)
    #[arg(long, value_name = "C.json")]
    config: Option<PathBuf>,
}

#[derive(Args)]
struct ModesArgs {
    #[command(flatten)]
    config: ConfigArg,
    /// Constant hub speed W of the linearisation (rad/s)
    #[arg(long, value_name = "W", default_value_t = 0.0, value_parser = finite)]
    omega: f64,
}

#[derive(Args)]
struct SimulateArgs {
    #[command(flatten)]
    config: ConfigArg,
    /// Scene document (JSON, docs/interface.md §3); omitted: the paper's scene
    #[arg(long, value_name = "S.json")]
    scene: Option<PathBuf>,
    /// Output CSV file
    #[arg(long, value_name = "out.csv")]
    out: PathBuf,
    /// `all`, or comma-separated CSV columns (t is always written; q, qd = every
    /// modal coordinate, rate); only the outputs listed are computed (J_eff and
    /// the energies cost the most)
    #[arg(long, value_name = "LIST", default_value = "all")]
    outputs: String,
}

#[derive(Args)]
struct CampbellArgs {
    #[command(flatten)]
    config: ConfigArg,
    /// Highest hub speed W (rad/s, > 0)
    #[arg(long = "omega-max", value_name = "W", value_parser = positive)]
    omega_max: f64,
    /// Number of hub speeds N from 0 to W, evenly spaced (2..=10000)
    #[arg(long, value_name = "N", value_parser = integer_in::<2, 10000>)]
    points: usize,
    /// The K lowest modes per speed (>= 1)
    #[arg(long, value_name = "K", default_value = "12", value_parser = integer_in::<1, { usize::MAX }>)]
    modes: usize,
}

#[derive(Args)]
struct FmuArgs {
    #[command(flatten)]
    config: ConfigArg,
    /// The .fmu archive to write
    #[arg(long, value_name = "fmu/RotatingPlate.fmu")]
    out: PathBuf,
}

#[derive(Args)]
struct DriveFmuArgs {
    /// Drive parameters (JSON of `rotating_plate::drive::DriveParams`, docs/model.md §8); omitted: the defaults of §8.7
    #[arg(long, value_name = "drive.json")]
    config: Option<PathBuf>,
    /// The .fmu archive to write
    #[arg(long, value_name = "fmu/DriveMotor.fmu")]
    out: PathBuf,
}

/// A model level (docs/model.md §4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum LevelArg {
    Rigid,
    Linear,
    Stiffened,
    Averaged,
    Nonlinear,
    Full,
}

impl LevelArg {
    fn level(self) -> Level {
        match self {
            LevelArg::Rigid => Level::Rigid,
            LevelArg::Linear => Level::Linear,
            LevelArg::Stiffened => Level::Stiffened,
            LevelArg::Averaged => Level::Averaged,
            LevelArg::Nonlinear => Level::Nonlinear,
            LevelArg::Full => Level::Full,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum YesNo {
    Yes,
    No,
}

#[derive(Args)]
struct RecommendArgs {
    #[command(flatten)]
    config: ConfigArg,
    /// Scene document (JSON); omitted: the paper's scene
    #[arg(long, value_name = "S.json")]
    scene: Option<PathBuf>,
    /// Target error E (> 0) of w_probe (and with --torque yes of tau_hub)
    #[arg(long, value_name = "E", default_value_t = 1e-3, value_parser = positive)]
    target: f64,
    /// Run the scene up to T (s; default and maximum: the scene's t_end)
    #[arg(long = "t-end", value_name = "T", value_parser = positive)]
    t_end: Option<f64>,
    /// Candidates with 1..=K transverse modes per direction (1..=12); the reference has K
    #[arg(long = "max-modes", value_name = "K", default_value = "3", value_parser = integer_in::<1, 12>)]
    max_modes: usize,
    /// Whether the tau_hub error must also be within E
    #[arg(long, value_name = "yes|no", default_value = "no")]
    torque: YesNo,
    /// Candidate levels, comma-separated (default all five)
    #[arg(
        long,
        value_name = "L1,L2,..",
        value_delimiter = ',',
        default_value = "rigid,linear,stiffened,averaged,nonlinear,full"
    )]
    levels: Vec<LevelArg>,
    /// Level of the reference model
    #[arg(long, value_name = "LEVEL", default_value = "full")]
    reference: LevelArg,
    /// Also write the rows and the picks for several targets as JSON
    #[arg(long, value_name = "out.json")]
    json: Option<PathBuf>,
}

/// `--x` value parsers (clap reports their message with the option named, exit 2).
fn finite(s: &str) -> Result<f64, String> {
    let v: f64 = s.trim().parse().map_err(|_| format!("`{s}` is not a number"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("`{s}` must be finite"))
    }
}

fn positive(s: &str) -> Result<f64, String> {
    let v = finite(s)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(format!("{v} must be > 0"))
    }
}

/// An integer in LO..=HI, also written as a number with no fraction
/// (`1e3`, `10.0`).
fn integer_in<const LO: usize, const HI: usize>(s: &str) -> Result<usize, String> {
    let v = finite(s)?;
    if v.fract() == 0.0 && v >= LO as f64 && v <= HI as f64 {
        Ok(v as usize)
    } else if HI == usize::MAX {
        Err(format!("{v} must be an integer >= {LO}"))
    } else {
        Err(format!("{v} must be an integer in {LO}..={HI}"))
    }
}

/// Why a command failed, one class per exit status.
enum Fail {
    /// 2: a bad option value found after parsing.
    Usage(String),
    /// 3: the configuration or scene document.
    Config(String),
    /// 4: assembly or integration.
    Numerical(String),
    /// 5: reading or writing a file (or stdout).
    Io(String),
    /// The reader of stdout has gone: exit quietly with 0.
    ClosedPipe,
}

impl Fail {
    fn code(&self) -> u8 {
        match self {
            Fail::Usage(_) => 2,
            Fail::Config(_) => 3,
            Fail::Numerical(_) => 4,
            Fail::Io(_) => 5,
            Fail::ClosedPipe => 0,
        }
    }
}

/// A failed study of `plate recommend`: the class of its typed error.
impl From<rotating_plate::model_levels::RunError> for Fail {
    fn from(e: rotating_plate::model_levels::RunError) -> Fail {
        use rotating_plate::model_levels::RunError;
        match e {
            RunError::Config(_) => Fail::Config(e.to_string()),
            RunError::Assembly(_) | RunError::Integration { .. } => Fail::Numerical(e.to_string()),
        }
    }
}

/// A failed `plate fmu` / `plate drive-fmu`: the class of its typed error.
impl From<rotating_plate::fmu::PackError> for Fail {
    fn from(e: rotating_plate::fmu::PackError) -> Fail {
        use rotating_plate::fmu::PackError;
        match e {
            PackError::Config(_) | PackError::Parameters(_) => Fail::Config(e.to_string()),
            PackError::Assembly(_) => Fail::Numerical(e.to_string()),
            PackError::Description(_) | PackError::Io(_) => Fail::Io(e.to_string()),
        }
    }
}

/// A failed write to stdout.
fn stdout_error(e: std::io::Error) -> Fail {
    if e.kind() == std::io::ErrorKind::BrokenPipe {
        Fail::ClosedPipe
    } else {
        Fail::Io(format!("cannot write to stdout: {e}"))
    }
}

/// A line on stderr; a closed stderr is ignored (nothing else could report it).
fn note(msg: &str) {
    let _ = writeln!(std::io::stderr(), "{msg}");
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            // help and version go to stdout with status 0, usage errors to
            // stderr with 2; a closed stream is not an error of ours
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { 2 } else { 0 });
        }
    };
    match run(cli.cmd) {
        Ok(()) => ExitCode::SUCCESS,
        Err(Fail::ClosedPipe) => ExitCode::SUCCESS,
        Err(f) => {
            let code = f.code();
            let (Fail::Usage(m) | Fail::Config(m) | Fail::Numerical(m) | Fail::Io(m)) = f else {
                unreachable!("handled above")
            };
            note(&format!("plate: {m}"));
            ExitCode::from(code)
        }
    }
}

fn run(cmd: Cmd) -> Result<(), Fail> {
    match cmd {
        Cmd::Modes(a) => {
            let cfg = load_config(&a.config)?;
            let plate = assemble(&cfg)?;
            let fr = plate.frequencies(a.omega);
            let json = serde_json::json!({
                "omega": a.omega,
                "frequencies": fr.frequencies,
                "squared": fr.squared,
                "labels": fr.labels,
            });
            let mut out = std::io::stdout().lock();
            writeln!(out, "{}", serde_json::to_string_pretty(&json).expect("JSON of numbers and strings"))
                .and_then(|()| out.flush())
                .map_err(stdout_error)
        }
        Cmd::Campbell(a) => {
            let cfg = load_config(&a.config)?;
            let plate = assemble(&cfg)?;
            campbell(&plate, a.omega_max, a.points, a.modes)
        }
        Cmd::Simulate(a) => {
            let cfg = load_config(&a.config)?;
            let scene = load_scene(a.scene.as_deref())?;
            simulate(&cfg, &scene, &a.out, &a.outputs)
        }
        Cmd::Fmu(a) => {
            let cfg = load_config(&a.config)?;
            rotating_plate::fmu::plate::pack::pack_fmu(&cfg, &a.out)?;
            note(&format!("plate: wrote {}", a.out.display()));
            Ok(())
        }
        Cmd::DriveFmu(a) => {
            let p = match &a.config {
                None => rotating_plate::drive::DriveParams::default(),
                Some(path) => {
                    let text = std::fs::read_to_string(path)
                        .map_err(|e| Fail::Io(format!("cannot read {}: {e}", path.display())))?;
                    rotating_plate::fmu::motor::DriveFmu::params_from_json(&text)
                        .map_err(|e| Fail::Config(format!("{}: {e}", path.display())))?
                }
            };
            rotating_plate::fmu::motor::pack::pack_fmu(&p, &a.out)?;
            note(&format!("plate: wrote {}", a.out.display()));
            Ok(())
        }
        Cmd::Recommend(a) => recommend(a),
    }
}

/// The configuration of `--config` (or the default), validated and within
/// the cost budget; a warning of the budget goes to stderr.
fn load_config(arg: &ConfigArg) -> Result<Config, Fail> {
    let cfg = match &arg.config {
        None => Config::default(),
        Some(path) => {
            let text =
                std::fs::read_to_string(path).map_err(|e| Fail::Io(format!("cannot read {}: {e}", path.display())))?;
            Config::from_json(&text).map_err(|e| Fail::Config(format!("{}: {e}", path.display())))?
        }
    };
    budget(&cfg, arg.config.as_deref())?;
    Ok(cfg)
}

/// [`cost::check`]: refused over the hard budget, a warning over the soft one.
fn budget(cfg: &Config, path: Option<&Path>) -> Result<(), Fail> {
    let at = path.map_or("default configuration".to_string(), |p| p.display().to_string());
    match cost::check(cfg) {
        Ok(None) => Ok(()),
        Ok(Some(w)) => {
            note(&format!("plate: warning: {at}: {w}"));
            Ok(())
        }
        Err(e) => Err(Fail::Config(format!("{at}: {e}"))),
    }
}

fn load_scene(path: Option<&Path>) -> Result<Scene, Fail> {
    match path {
        None => Ok(Scene::paper()),
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| Fail::Io(format!("cannot read {}: {e}", p.display())))?;
            Scene::from_json(&text).map_err(|e| Fail::Config(format!("{}: {e}", p.display())))
        }
    }
}

/// Calls `f(message)` at most once a second, the first time one second
/// after the start.
struct Throttle {
    last: Cell<Instant>,
    start: Instant,
}

impl Throttle {
    fn new() -> Throttle {
        let now = Instant::now();
        Throttle { last: Cell::new(now), start: now }
    }
    fn tick(&self, f: impl FnOnce(f64)) {
        let now = Instant::now();
        if now.duration_since(self.last.get()) >= Duration::from_secs(1) {
            self.last.set(now);
            f(now.duration_since(self.start).as_secs_f64());
        }
    }
}

/// Assembles the plate, reporting progress on stderr at most once a
/// second once it has taken a second.
fn assemble(cfg: &Config) -> Result<Plate, Fail> {
    let est = cost::estimate(cfg);
    let throttle = Throttle::new();
    let hook = |f: f64| {
        throttle.tick(|el| {
            note(&format!(
                "plate: assembling: {:.0} % after {el:.0} s (estimated {} in all)",
                100.0 * f.min(1.0),
                cost::seconds(est.assembly_s)
            ))
        })
    };
    Plate::try_new_with_progress(cfg, &hook).map_err(|e| Fail::Numerical(format!("assembly failed: {e}")))
}

/// The Campbell table (`CAMPBELL_HEADER`): one row per hub speed and mode,
/// the modes in ascending order of their squared frequency ω² at that speed.
/// A mode with growth rate σ > 0 has lost stability: `divergence` (ω² < 0,
/// σ = √(−ω²), it does not oscillate: frequency 0) or `flutter` (ω² > 0,
/// oscillating at ω while growing at σ).
fn campbell(plate: &Plate, wmax: f64, n: usize, modes: usize) -> Result<(), Fail> {
    let out = std::io::stdout();
    let mut out = std::io::BufWriter::new(out.lock());
    writeln!(out, "{CAMPBELL_HEADER}").map_err(stdout_error)?;
    let hz = 1.0 / (2.0 * std::f64::consts::PI);
    let throttle = Throttle::new();
    for k in 0..n {
        let w = wmax * k as f64 / (n - 1) as f64;
        let fr = plate.frequencies(w);
        for i in 0..fr.squared.len().min(modes) {
            let (lam, growth) = (fr.squared[i], fr.growth[i]);
            let (status, freq) = if growth > 0.0 {
                if lam < 0.0 {
                    ("divergence", 0.0)
                } else {
                    ("flutter", lam.sqrt())
                }
            } else {
                ("stable", lam.max(0.0).sqrt())
            };
            writeln!(
                out,
                "{w:.10e},{:.10e},{},\"{}\",{status},{freq:.10e},{:.10e},{growth:.10e},{lam:.10e}",
                w * hz,
                i + 1,
                fr.labels[i],
                freq * hz
            )
            .map_err(stdout_error)?;
        }
        throttle.tick(|el| note(&format!("plate campbell: {} of {n} speeds after {el:.0} s", k + 1)));
    }
    out.flush().map_err(stdout_error)
}

/// Columns of `plate campbell` (units in the names; README "Campbell diagrams").
const CAMPBELL_HEADER: &str = "hub_speed_rad_s,hub_speed_hz,mode,label,status,frequency_rad_s,frequency_hz,growth_rate_1_s,squared_frequency_rad2_s2";

fn recommend(a: RecommendArgs) -> Result<(), Fail> {
    use rotating_plate::model_levels::{self as ml, Candidate};
    let cfg = load_config(&a.config)?;
    let scene = load_scene(a.scene.as_deref())?;
    let t_end = a.t_end.unwrap_or(scene.t_end);
    if t_end > scene.t_end {
        return Err(Fail::Usage(format!("--t-end: {t_end} must lie in (0, {}] s (the scene's end)", scene.t_end)));
    }
    let (k, torque) = (a.max_modes, a.torque == YesNo::Yes);
    let levels: Vec<Level> = a.levels.iter().map(|l| l.level()).collect();
    let cands = ml::candidates(&cfg, k, &levels);
    let reference = Candidate { level: a.reference.level(), transverse: ml::grid(&cfg, k) };
    // the plan, every model checked against the budget before anything runs
    let describe = |c: &Candidate| -> Result<String, Fail> {
        let cc = ml::candidate_config(&cfg, *c);
        cost::check(&cc)
            .map_err(|e| Fail::Config(format!("{} {}x{}: {e}", c.level.name(), c.transverse[0], c.transverse[1])))?;
        let e = cost::estimate(&cc);
        Ok(format!("{} {}x{} ({} dofs)", c.level.name(), c.transverse[0], c.transverse[1], e.sizes.nd))
    };
    let plan_ref = describe(&reference)?;
    let plan_cands = cands.iter().map(describe).collect::<Result<Vec<_>, _>>()?;
    {
        let mut out = std::io::stdout().lock();
        writeln!(
            out,
            "plan: reference {plan_ref}; scene up to t = {t_end} s, outputs every {} s; target {:e} on {}",
            scene.dt_out,
            a.target,
            if torque { "w_probe and tau_hub" } else { "w_probe" }
        )
        .and_then(|()| writeln!(out, "plan: {} candidates: {}", plan_cands.len(), plan_cands.join(", ")))
        .and_then(|()| {
            writeln!(
                out,
                "plan: ranked by counted work (cost-model operations per simulated second, deterministic), then dofs"
            )
        })
        .and_then(|()| out.flush())
        .map_err(stdout_error)?;
    }
    let s = ml::study(&cfg, &scene, t_end, reference, &cands, |m| note(&format!("plate recommend: {m}")))?;
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    let mut lines = vec![format!(
        "reference: level {}, transverse {:?} ({} dofs), {:.3e} s per simulated s, {:.3e} operations per simulated s; scene up to t = {t_end} s",
        reference.level.name(),
        reference.transverse,
        s.reference_nd,
        s.reference_cost,
        s.reference_work
    )];
    lines.push(format!(
        "{:<10} {:>8} {:>5} {:>10} {:>10} {:>12} {:>10} {:>12}",
        "level", "modes", "dofs", "err w", "err tau", "s/sim-s", "rhs", "ops/sim-s"
    ));
    for r in &s.rows {
        lines.push(format!(
            "{:<10} {:>8} {:>5} {:>10.2e} {:>10.2e} {:>12.3e} {:>10} {:>12.3e}",
            r.candidate.level.name(),
            format!("{}x{}", r.candidate.transverse[0], r.candidate.transverse[1]),
            r.nd,
            r.err_w,
            r.err_tau,
            r.cost,
            r.rhs,
            r.work
        ));
    }
    let rank: Vec<String> = ml::ranking(&s)
        .iter()
        .map(|r| format!("{} {}x{}", r.candidate.level.name(), r.candidate.transverse[0], r.candidate.transverse[1]))
        .collect();
    lines.push(format!("ranking by counted work (cheapest first): {}", rank.join(", ")));
    let best = ml::recommend(&s, a.target, torque);
    lines.push(match best {
        Some(r) => format!(
            "recommendation for target {:e} ({}): level {}, transverse modes [{}, {}] (error w {:.2e}, tau {:.2e}; {:.1}x less work than the reference){}",
            a.target,
            if torque { "w_probe and tau_hub" } else { "w_probe" },
            r.candidate.level.name(),
            r.candidate.transverse[0],
            r.candidate.transverse[1],
            r.err_w,
            r.err_tau,
            s.reference_work / r.work.max(1e-300),
            if r.candidate == reference {
                "\n  = the reference itself: nothing cheaper is within the target; run with a larger --max-modes to see its own error"
            } else {
                ""
            }
        ),
        None => format!(
            "recommendation for target {:e}: no candidate is within the target; use more than {k} modes per direction",
            a.target
        ),
    });
    for l in &lines {
        writeln!(out, "{l}").map_err(stdout_error)?;
    }
    out.flush().map_err(stdout_error)?;
    if let Some(path) = &a.json {
        let pick_json = |r: &ml::Row| {
            serde_json::json!({"level": r.candidate.level.name(), "transverse": r.candidate.transverse, "dofs": r.nd,
                "cost_s_per_s": r.cost, "work_ops_per_s": r.work})
        };
        let rows: Vec<_> = s
            .rows
            .iter()
            .map(|r| {
                serde_json::json!({"level": r.candidate.level.name(), "transverse": r.candidate.transverse, "dofs": r.nd,
                    "err_w": r.err_w, "err_tau": r.err_tau, "cost_s_per_s": r.cost, "work_ops_per_s": r.work, "rhs": r.rhs})
            })
            .collect();
        let by_target: Vec<_> = [1e-1, 1e-2, 1e-3, 1e-4, 1e-6]
            .iter()
            .map(|&e| {
                let pick = |tq: bool| ml::recommend(&s, e, tq).map(pick_json);
                serde_json::json!({"target": e, "w_probe": pick(false), "w_probe_and_tau": pick(true)})
            })
            .collect();
        let doc = serde_json::json!({
            "t_end": t_end, "target": a.target, "torque": torque,
            "reference": {"level": reference.level.name(), "transverse": reference.transverse, "dofs": s.reference_nd,
                "cost_s_per_s": s.reference_cost, "work_ops_per_s": s.reference_work},
            "rows": rows,
            "ranking": ml::ranking(&s).iter().map(|r| serde_json::json!({"level": r.candidate.level.name(), "transverse": r.candidate.transverse})).collect::<Vec<_>>(),
            "recommended": best.map(|r| serde_json::json!({"level": r.candidate.level.name(), "transverse": r.candidate.transverse})),
            "by_target": by_target,
        });
        std::fs::write(path, serde_json::to_string_pretty(&doc).expect("JSON of numbers and strings"))
            .map_err(|e| Fail::Io(format!("cannot write {}: {e}", path.display())))?;
    }
    Ok(())
}

/// Runs the scene and writes the CSV. Every row computed is written: if the
/// integration fails, the rows up to the failure are written and flushed
/// before the error (exit status 4) is reported.
fn simulate(cfg: &Config, scene: &Scene, out_path: &Path, outputs: &str) -> Result<(), Fail> {
    let nd = cfg.n_states();
    let (columns, groups) = variables::csv_columns(nd, outputs).map_err(|e| Fail::Usage(format!("--outputs: {e}")))?;
    let t0 = Instant::now();
    let plate = assemble(cfg)?;
    let t_asm = t0.elapsed();
    let nd = plate.nd;
    let n_points = plate.asm.pts.len();
    // the model's range (docs/model.md §5.8): a row beyond it ends the run
    let bounds = Bounds::of(&plate);
    let labels = rotating_plate::model::modal_labels(cfg);
    let mut sim = Simulation::new(plate);
    let shown = out_path.display();
    let file = std::fs::File::create(out_path).map_err(|e| Fail::Io(format!("cannot write {shown}: {e}")))?;
    let write_err = |e: std::io::Error| Fail::Io(format!("cannot write {shown}: {e}"));
    let mut w = std::io::BufWriter::new(file);
    let header = variables::csv_header(nd);
    let names: Vec<&str> = columns.iter().map(|&i| header[i].as_str()).collect();
    writeln!(w, "{}", names.join(",")).map_err(write_err)?;
    let profile = scene.profile.clone();
    let hub = move |t: f64| profile.eval(t);
    let (w0, wd0) = hub(0.0);
    if !sim.settle_start(w0, wd0) {
        return Err(Fail::Numerical(rotating_plate::model::START_STATE_UNDEFINED.into()));
    }
    let mut row = Vec::new();
    let mut write_row =
        |sim: &mut Simulation, t: f64, q: &[f64], qd: &[f64], w: &mut dyn Write| -> std::io::Result<()> {
            let (om, omd) = hub(t);
            let o = sim.outputs_of(q, qd, om, omd, groups);
            variables::csv_row(t, om, omd, q, qd, &o, &mut row);
            for (k, &i) in columns.iter().enumerate() {
                if k > 0 {
                    w.write_all(b",")?;
                }
                write!(w, "{:.12e}", row[i])?;
            }
            w.write_all(b"\n")
        };
    let q0 = sim.q().to_vec();
    let qd0 = sim.qd().to_vec();
    write_row(&mut sim, 0.0, &q0, &qd0, &mut w).map_err(write_err)?;
    let mut written = 1u64;
    let mut t_written = 0.0;
    // Observations are gathered per chunk, then written (the observer cannot
    // borrow the simulation it runs inside).
    let n_out = (scene.t_end / scene.dt_out).round() as u64;
    let chunk = 1000u64;
    let mut k0 = 0u64;
    let mut rows: Vec<(f64, Vec<f64>, Vec<f64>)> = Vec::new();
    let throttle = Throttle::new();
    while k0 < n_out {
        let k1 = (k0 + chunk).min(n_out);
        let t_end = if k1 == n_out { scene.t_end } else { k1 as f64 * scene.dt_out };
        rows.clear();
        let hubp = scene.profile.clone();
        let r = sim.advance_observed(
            &move |t| hubp.eval(t),
            t_end,
            u64::MAX / 4,
            scene.dt_out,
            scene.dt_out,
            &mut |t, q, qd| rows.push((t, q.to_vec(), qd.to_vec())),
        );
        // the rows observed before a failure are results too; a state
        // beyond the bounds is not, and ends the run
        for (t, q, qd) in &rows {
            let name = |i: usize| format!("q[{}] ({})", i + 1, labels[i]);
            let rate = |i: usize| format!("qd[{}] ({})", i + 1, labels[i]);
            if let Err(v) = bounds.check_state(q, qd, name, rate) {
                w.flush().map_err(write_err)?;
                let (om, _) = scene.profile.eval(*t);
                return Err(Fail::Numerical(format!(
                    "the run has diverged: at t = {t:e} s {v}{}; {shown} holds the {written} rows up to t = {t_written} s",
                    rotating_plate::model::bounds::divergence_hint(cfg, om.abs(), bounds.omega_crit)
                )));
            }
            write_row(&mut sim, *t, q, qd, &mut w).map_err(write_err)?;
            written += 1;
            t_written = *t;
        }
        if let Err(e) = r {
            w.flush().map_err(write_err)?;
            return Err(Fail::Numerical(format!(
                "integration failed: {e}; {shown} holds the {written} rows up to t = {t_written} s"
            )));
        }
        k0 = k1;
        throttle.tick(|el| note(&format!("plate simulate: t = {t_end} of {} s after {el:.0} s", scene.t_end)));
    }
    w.flush().map_err(write_err)?;
    let st = sim.stats();
    note(&format!(
        "plate simulate: {} dofs, level {}, assembly {:.4} s, run {:.6} s, {} steps ({} rejected), {} rhs evaluations, {} quadrature points, method {}, rtol {:e}, atol {:e}",
        nd,
        cfg.level.name(),
        t_asm.as_secs_f64(),
        t0.elapsed().as_secs_f64() - t_asm.as_secs_f64(),
        st.steps_accepted,
        st.steps_rejected,
        st.rhs_evaluations,
        n_points,
        rotating_plate::simulation::method_label_of(cfg),
        cfg.rtol(),
        cfg.atol()
    ));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::Fail;
    use rotating_plate::config::ConfigError;
    use rotating_plate::fmu::PackError;
    use rotating_plate::integrators::IntegrationError;
    use rotating_plate::model::AssemblyError;
    use rotating_plate::model_levels::RunError;

    fn config_error() -> ConfigError {
        ConfigError { field: "material.nu".into(), message: "value 0.7 is not allowed".into() }
    }

    /// Issue 9 item 3: the exit status follows the kind of the typed error
    /// (3 configuration, 4 numerical, 5 input/output), its text unchanged.
    #[test]
    fn exit_status_follows_the_error_type() {
        let cases: Vec<(Fail, u8, &str)> = vec![
            (
                RunError::Config(config_error()).into(),
                3,
                "configuration field `material.nu`: value 0.7 is not allowed",
            ),
            (
                RunError::Assembly(AssemblyError::MassNotPositiveDefinite).into(),
                4,
                "the mass matrix is not positive definite (parameters out of a representable range)",
            ),
            (
                RunError::Integration { label: "full [3, 3]".into(), source: IntegrationError::NonFinite { t: 1.0 } }
                    .into(),
                4,
                "full [3, 3]: non-finite right-hand side at t = 1e0 s",
            ),
            (PackError::Config(config_error()).into(), 3, "configuration field `material.nu`: value 0.7 is not allowed"),
            (
                PackError::Assembly(AssemblyError::NonFiniteMatrices).into(),
                4,
                "cannot build the model: assembly produced non-finite matrices (parameters out of a representable range)",
            ),
            (PackError::Io("cannot read x.so".into()).into(), 5, "cannot read x.so"),
            (PackError::Description("bad table".into()).into(), 5, "bad table"),
        ];
        for (fail, code, text) in cases {
            assert_eq!(fail.code(), code, "{text}");
            let (Fail::Usage(m) | Fail::Config(m) | Fail::Numerical(m) | Fail::Io(m)) = fail else {
                panic!("{text}: not a failure with a message")
            };
            assert_eq!(m, text);
        }
    }
}
