//! The `plate` command line as a user meets it (docs/interface.md §2): help
//! and version, the exit status of each failure class, a closed stdout,
//! `plate recommend`'s plan and deterministic ranking, clear messages for
//! bad configuration documents, the cost budget, and the rows a failed
//! `plate simulate` keeps. Runs the built binary.

use std::io::Read;
use std::path::PathBuf;
use std::process::{Command, Output, Stdio};

fn plate() -> Command {
    Command::new(env!("CARGO_BIN_EXE_plate"))
}

fn run(args: &[&str]) -> Output {
    plate().args(args).output().expect("cannot run plate")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// A file in a fresh directory of this test.
fn file(test: &str, name: &str, content: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("plate-cli-{}-{test}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, content).unwrap();
    p
}

fn code(o: &Output) -> i32 {
    o.status.code().expect("exited, not killed by a signal")
}

#[test]
fn help_on_every_subcommand_names_its_options() {
    let cases: &[(&str, &[&str])] = &[
        ("modes", &["--config", "--omega"]),
        ("simulate", &["--config", "--scene", "--out", "--outputs"]),
        ("campbell", &["--config", "--omega-max", "--points", "--modes"]),
        ("fmu", &["--config", "--out"]),
        (
            "recommend",
            &[
                "--config",
                "--scene",
                "--target",
                "--t-end",
                "--max-modes",
                "--torque",
                "--levels",
                "--reference",
                "--json",
            ],
        ),
    ];
    for (cmd, opts) in cases {
        for help in ["--help", "-h"] {
            let o = run(&[cmd, help]);
            assert_eq!(code(&o), 0, "{cmd} {help}: {}", text(&o.stderr));
            let out = text(&o.stdout);
            for opt in *opts {
                assert!(out.contains(opt), "{cmd} {help} does not name {opt}:\n{out}");
            }
            assert!(out.contains("Exit status"), "{cmd}: exit codes missing");
        }
        let o = run(&["help", cmd]);
        assert_eq!(code(&o), 0);
        assert!(text(&o.stdout).contains(opts[0]));
    }
    let o = run(&["--help"]);
    assert_eq!(code(&o), 0);
    for cmd in ["modes", "simulate", "campbell", "fmu", "recommend"] {
        assert!(text(&o.stdout).contains(cmd), "plate --help lists {cmd}");
    }
    // the value sets are shown
    let o = run(&["recommend", "--help"]);
    let out = text(&o.stdout);
    assert!(out.contains("stiffened") && out.contains("nonlinear") && out.contains("yes"), "{out}");
}

#[test]
fn version() {
    let o = run(&["--version"]);
    assert_eq!(code(&o), 0);
    assert_eq!(text(&o.stdout).trim(), format!("plate {}", env!("CARGO_PKG_VERSION")));
}

/// One example of each failure class and its exit status: 2 usage, 3
/// configuration, 4 numerical, 5 input/output.
#[test]
fn exit_status_per_failure_class() {
    // usage
    for args in [
        &["modes", "--bogus", "1"][..],
        &["campbell", "--omega-max", "0", "--points", "5"],
        &["campbell", "--omega-max", "100", "--points", "1"],
        &["recommend", "--torque", "maybe"],
        &["recommend", "--levels", "linear,quantum"],
        &["frobnicate"],
        &[],
    ] {
        let o = run(args);
        assert_eq!(code(&o), 2, "{args:?}: {}", text(&o.stderr));
        assert!(!text(&o.stderr).is_empty());
    }
    let o = run(&["recommend", "--levels", "linear,quantum"]);
    assert!(text(&o.stderr).contains("quantum") && text(&o.stderr).contains("stiffened"), "{}", text(&o.stderr));
    // configuration
    let c = file("codes", "nu.json", r#"{"material": {"nu": 0.7}}"#);
    let o = run(&["modes", "--config", c.to_str().unwrap()]);
    assert_eq!(code(&o), 3, "{}", text(&o.stderr));
    assert!(text(&o.stderr).contains("material.nu") && text(&o.stderr).contains("(-1, 0.5)"));
    let s = file("codes", "scene.json", r#"{"profile": "constant", "omega": 1, "t_end": -1, "dt_out": 0.1}"#);
    let out = file("codes", "o.csv", "");
    let o = run(&["simulate", "--scene", s.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code(&o), 3, "{}", text(&o.stderr));
    assert!(text(&o.stderr).contains("t_end"));
    // input/output
    let o = run(&["modes", "--config", "/nonexistent/plate/c.json"]);
    assert_eq!(code(&o), 5, "{}", text(&o.stderr));
    assert!(text(&o.stderr).contains("cannot read /nonexistent/plate/c.json"));
    let o = run(&["simulate", "--out", "/nonexistent/plate/out.csv"]);
    assert_eq!(code(&o), 5, "{}", text(&o.stderr));
    // numerical: see simulate_keeps_every_row_computed_before_a_failure
}

/// Packing: invalid drive parameters are a configuration error (3), a
/// missing shared library an input/output error (5), whatever the command.
#[test]
fn fmu_packing_exit_status_per_error_kind() {
    let d = file("pack", "drive.json", r#"{"motor": {"R": -1}}"#);
    let out = file("pack", "d.fmu", "");
    let o = run(&["drive-fmu", "--config", d.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code(&o), 3, "{}", text(&o.stderr));
    let o = plate()
        .args(["fmu", "--out", out.to_str().unwrap()])
        .env("ROTATING_PLATE_SO", "/nonexistent/plate/lib.so")
        .output()
        .expect("cannot run plate");
    assert_eq!(code(&o), 5, "{}", text(&o.stderr));
    assert!(
        text(&o.stderr).contains("ROTATING_PLATE_SO=/nonexistent/plate/lib.so is not a file"),
        "{}",
        text(&o.stderr)
    );
    let o = plate()
        .args(["drive-fmu", "--out", out.to_str().unwrap()])
        .env("DRIVE_MOTOR_SO", "/nonexistent/plate/lib.so")
        .output()
        .expect("cannot run plate");
    assert_eq!(code(&o), 5, "{}", text(&o.stderr));
}

/// A reader that stops early (`plate ... | head -c 10`) ends `plate`
/// quietly with status 0, never with a panic.
#[test]
fn closed_stdout_exits_quietly() {
    // a reader gone before the first write (modes writes one small block)
    // and one that stops after 10 bytes of a long table
    let c = file("pipe", "c.json", r#"{"modes": {"transverse": [8, 8]}}"#);
    let mut child = plate()
        .args(["modes", "--config", c.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    assert_eq!(code(&o), 0, "{}", text(&o.stderr));
    assert!(!text(&o.stderr).contains("panicked"), "{}", text(&o.stderr));

    let mut child = plate()
        .args(["campbell", "--omega-max", "3000", "--points", "3000"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = [0u8; 10];
    child.stdout.as_mut().unwrap().read_exact(&mut first).unwrap();
    assert_eq!(&first, b"hub_speed_");
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    assert_eq!(code(&o), 0, "{}", text(&o.stderr));
    let err = text(&o.stderr);
    assert!(!err.contains("panicked") && !err.contains("Broken pipe") && !err.contains("error"), "quiet: {err}");

    let mut child = plate().args(["--help"]).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    assert!(!text(&o.stderr).contains("panicked"), "{}", text(&o.stderr));
}

/// Issue 8 item 6: a document that is not an object, default in-plane
/// counts over the limit, a syntax error: each a clear message and status 3.
#[test]
fn bad_documents_get_clear_messages() {
    let cases = [
        ("array.json", "[]", "must be a JSON object"),
        ("strings.json", r#"["cfff"]"#, "must be a JSON object"),
        ("inplane.json", r#"{"modes": {"transverse": [40, 1]}}"#, "modes.transverse"),
        (
            "syntax.json",
            "{\n  \"level\": \"full\"\n  \"boundary\": \"cfff\"\n}",
            "JSON syntax error at line 3, column 3",
        ),
        ("section.json", r#"{"plate": [1, 0.5, 0.02]}"#, "configuration field `plate`: must be a JSON object"),
    ];
    for (name, json, want) in cases {
        let c = file("docs", name, json);
        let o = run(&["modes", "--config", c.to_str().unwrap()]);
        let err = text(&o.stderr);
        assert_eq!(code(&o), 3, "{name}: {err}");
        assert!(err.contains(want), "{name}: {err}");
        assert!(err.contains(name), "{name}: the file is named: {err}");
        assert!(o.stdout.is_empty());
    }
    let c = file("docs", "inplane2.json", r#"{"modes": {"transverse": [40, 1]}}"#);
    let err = text(&run(&["modes", "--config", c.to_str().unwrap()]).stderr);
    assert!(err.contains("[84, 6]") && err.contains("80"), "{err}");
}

/// Over the hard budget: refused from the estimate alone, before any
/// assembly. Under a 1.5 GiB address-space limit an assembly of these
/// (tens of GiB) would abort; status 3 with the estimate shows none began.
#[test]
fn over_budget_configurations_are_refused_before_assembly() {
    let cases = [
        ("full20.json", r#"{"level": "full", "modes": {"transverse": [20, 20]}}"#),
        ("full_inplane80.json", r#"{"level": "full", "modes": {"transverse": [3, 3], "inplane": [80, 80]}}"#),
        ("stiffened20.json", r#"{"modes": {"transverse": [20, 20]}}"#),
    ];
    for (name, json) in cases {
        let c = file("budget", name, json);
        let t0 = std::time::Instant::now();
        let o = Command::new("sh")
            .args(["-c", &format!("ulimit -v 1500000 && exec \"$0\" modes --config {}", c.display())])
            .arg(env!("CARGO_BIN_EXE_plate"))
            .output()
            .unwrap();
        let err = text(&o.stderr);
        println!("{name}: refused in {:.3} s: {err}", t0.elapsed().as_secs_f64());
        assert_eq!(code(&o), 3, "{name}: {err}");
        assert!(err.contains("estimated assembly") && err.contains("peak memory") && err.contains("budget"), "{err}");
        assert!(!err.contains("assembling"), "{err}");
    }
    // under the hard budget but over the soft one: accepted with a warning
    // (shown here by a run that stops at a bad option right after loading)
    let c = file("budget", "soft.json", r#"{"level": "linear", "modes": {"transverse": [40, 40]}}"#);
    let out = file("budget", "o.csv", "");
    let o = run(&["simulate", "--config", c.to_str().unwrap(), "--out", out.to_str().unwrap(), "--outputs", "bogus"]);
    let err = text(&o.stderr);
    assert_eq!(code(&o), 2, "{err}");
    assert!(err.contains("plate: warning") && err.contains("estimated assembly") && err.contains("--outputs"), "{err}");
    assert!(!err.contains("assembling"), "{err}");
}

/// The linear level spun at twice its first frequency, from a deflection
/// of 1e-200 m (so that it reaches the bound after more than one block of
/// 1000 rows, at ln(1e200) / 2688 1/s = 0.17 s), diverges: the first output point beyond the model's bounds
/// (docs/model.md §5.8) ends the run with status 4 and a message naming the
/// coordinate, the bound and the critical speed, and the CSV holds every
/// row up to it (the last one at the time the message names, still within
/// the bound).
#[test]
fn simulate_keeps_every_row_computed_before_a_failure() {
    let c = file("fail", "c.json", r#"{"level": "linear", "initial": {"q": [1e-200, 0, 0, 0, 0, 0, 0, 0, 0]}}"#);
    let s = file("fail", "s.json", r#"{"profile": "constant", "omega": 3100, "t_end": 2.0, "dt_out": 1e-4}"#);
    let out = file("fail", "out.csv", "");
    let o = run(&[
        "simulate",
        "--config",
        c.to_str().unwrap(),
        "--scene",
        s.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--outputs",
        "w_probe",
    ]);
    let err = text(&o.stderr);
    assert_eq!(code(&o), 4, "{err}");
    assert!(err.contains("the run has diverged") && err.contains("q[1] (w3(1,1))"), "{err}");
    assert!(err.contains("beyond the model's bound") && err.contains("first critical speed"), "{err}");
    // "... holds the N rows up to t = T s"
    let tail = err.split("holds the ").nth(1).expect(&err);
    let n: usize = tail.split(' ').next().unwrap().parse().unwrap();
    let t: f64 = tail.split("up to t = ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
    let csv = std::fs::read_to_string(&out).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    println!("{n} rows up to t = {t} s; {err}");
    assert_eq!(csv.lines().next().unwrap(), "t,w_probe");
    assert_eq!(rows.len(), n);
    let last_t: f64 = rows.last().unwrap().split(',').next().unwrap().parse().unwrap();
    // the message and the CSV print the same time in their own formats
    assert!((last_t - t).abs() <= 1e-12 * t.abs().max(1.0), "{last_t} vs {t}");
    // every output point up to the failure, none missing
    assert_eq!(n, (t / 1e-4).round() as usize + 1);
    assert!(t > 0.05 && t < 2.0, "fails midway: {t}");
    // and the rows of the chunk that failed are among them
    assert_ne!(n % 1000, 1, "{n}");
    let w: f64 = rows.last().unwrap().split(',').nth(1).unwrap().parse().unwrap();
    // diverged to the bound (|q[1]| <= a / max|phi_1| = 1.03 m), not beyond it
    assert!(w.is_finite() && w.abs() > 0.1 && w.abs() <= 1.03, "diverged: {w}");
}

/// `plate recommend` states its plan before it runs, and ranks by counted
/// work: two runs give the same ranking and recommendation.
#[test]
fn recommend_states_its_plan_and_ranks_deterministically() {
    let s = file(
        "rec",
        "s.json",
        r#"{"profile": "spinup", "omega_s": 300, "t_ramp": 0.05, "t_end": 0.05, "dt_out": 1e-3}"#,
    );
    let args = [
        "recommend",
        "--scene",
        s.to_str().unwrap(),
        "--levels",
        "rigid,linear,stiffened",
        "--max-modes",
        "2",
        "--reference",
        "stiffened",
        "--target",
        "1e-2",
    ];
    let a = run(&args);
    let b = run(&args);
    assert_eq!(code(&a), 0, "{}", text(&a.stderr));
    assert_eq!(code(&b), 0, "{}", text(&b.stderr));
    let (sa, sb) = (text(&a.stdout), text(&b.stdout));
    let lines: Vec<&str> = sa.lines().collect();
    assert!(lines[0].starts_with("plan: reference stiffened 2x2 (4 dofs)"), "{sa}");
    assert!(
        lines[1] == "plan: 5 candidates: rigid 3x3 (0 dofs), linear 1x1 (1 dofs), linear 2x2 (4 dofs), stiffened 1x1 (1 dofs), stiffened 2x2 (4 dofs)",
        "{sa}"
    );
    let pick = |s: &str, p: &str| s.lines().find(|l| l.starts_with(p)).map(str::to_string).expect(p);
    assert_eq!(pick(&sa, "ranking by counted work"), pick(&sb, "ranking by counted work"));
    assert_eq!(pick(&sa, "recommendation"), pick(&sb, "recommendation"));
    let rank = pick(&sa, "ranking by counted work");
    assert!(rank.contains("(cheapest first): rigid 3x3, "), "rigid integrates nothing: {rank}");
    // the work column is identical too (the wall-time column is not)
    let work = |s: &str| {
        s.lines().skip(5).take(5).map(|l| l.split_whitespace().last().unwrap().to_string()).collect::<Vec<_>>()
    };
    assert_eq!(work(&sa), work(&sb));
}
