//! The `ked` command line beyond its happy paths, run as a user would (the built binary,
//! `CARGO_BIN_EXE_ked`): each subcommand's output format and the figures the README quotes
//! from it, the integrator options, and every kind of error exit (a bad mechanism file, a
//! missing file or library, an invalid option value) with its message and exit code. The
//! crate's Rust API is not used: the references are the README's tables, closed-form values
//! of the rigid linkage and relations between runs (a time step halved, a magnification
//! doubled). Runs use the 1-element mesh and short tables where the claim allows.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Crank AB, coupler BC, rocker DC, ground AD of the benchmark [m] (METHOD.md).
const CRANK: f64 = 0.3048;
const COUPLER: f64 = 0.9144;
const ROCKER: f64 = 0.762;
const GROUND: f64 = 0.9144;

/// The shared library `ked export` packs, as `cargo test` builds it (given with `--library`
/// so that the export tests do not depend on a `cargo build` having run first).
fn library() -> String {
    common::find_library()
        .expect("the library beside the test")
        .to_string_lossy()
        .into_owned()
}

/// Runs `ked args...`; returns its output (never panics on a failing exit).
fn ked(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ked"))
        .args(args)
        .output()
        .expect("run ked")
}

/// The seed's 18-dof model: one element per link, level linear (the defaults are 12 elements
/// per link at level stiffened: README, "Defaults"); the figures the tests below check are its.
const SEED: [&str; 4] = ["--elements-per-link", "1", "--level", "linear"];

/// `args` followed by the seed's flags.
fn seeded<'a>(args: &[&'a str]) -> Vec<&'a str> {
    let mut all = args.to_vec();
    all.extend_from_slice(&SEED);
    all
}

/// `ked args...`, which must succeed; returns (stdout, stderr).
fn ked_ok(args: &[&str]) -> (String, String) {
    let output = ked(args);
    let stdout = String::from_utf8(output.stdout).unwrap();
    let stderr = String::from_utf8(output.stderr).unwrap();
    assert!(
        output.status.success(),
        "ked {args:?} failed ({:?}): {stderr}",
        output.status
    );
    (stdout, stderr)
}

/// `ked args...`, which must fail with exit code `code`; returns its stderr (stdout must be
/// empty: no partial result on standard output).
fn ked_fails(args: &[&str], code: i32) -> String {
    let output = ked(args);
    let stderr = String::from_utf8(output.stderr).unwrap();
    assert_eq!(
        output.status.code(),
        Some(code),
        "ked {args:?}: exit status, stderr: {stderr}"
    );
    assert!(
        output.stdout.is_empty(),
        "ked {args:?} printed on stdout: {}",
        String::from_utf8_lossy(&output.stdout)
    );
    stderr
}

/// A folder for this test binary's files, fresh per test name.
fn scratch(name: &str) -> PathBuf {
    let path = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("ked cli {}", std::process::id()))
        .join(name);
    let _ = std::fs::remove_dir_all(&path);
    std::fs::create_dir_all(&path).unwrap();
    path
}

/// A CSV text as its header and rows of numbers.
fn csv(text: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut lines = text.lines();
    let header = lines
        .next()
        .expect("a header")
        .split(',')
        .map(str::to_owned)
        .collect();
    let rows = lines
        .map(|line| {
            line.split(',')
                .map(|x| {
                    x.parse()
                        .unwrap_or_else(|e| panic!("{x:?} in {line:?}: {e}"))
                })
                .collect()
        })
        .collect();
    (header, rows)
}

/// The column `name` of a CSV of `ked steady`.
fn column(text: &str, name: &str) -> Vec<f64> {
    let (header, rows) = csv(text);
    let k = header.iter().position(|h| h == name).unwrap();
    rows.iter().map(|r| r[k]).collect()
}

fn peak(values: &[f64]) -> f64 {
    values.iter().fold(0.0, |m: f64, x| m.max(x.abs()))
}

/// The README, whose tables some tests check.
fn readme() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap()
}

/// The cells of the README table rows that start with `| first |`.
fn readme_row(first: &str) -> Vec<String> {
    let prefix = format!("| {first} |");
    let line = readme()
        .lines()
        .find(|l| l.starts_with(&prefix))
        .unwrap_or_else(|| panic!("no README row {prefix}"))
        .to_owned();
    line.trim_matches('|')
        .split('|')
        .map(|c| c.trim().to_owned())
        .collect()
}

// ---------------------------------------------------------------------------------------------
// modes

/// `ked modes`: a CSV of `--count` frequencies per crank angle, increasing, equal to the README's
/// table (1 and 8 elements per link, 0 and 90 degrees, printed to 0.1 Hz).
#[test]
fn modes_are_the_readme_table() {
    for (elements, cell) in [("1", 1), ("8", 2)] {
        let (out, _) = ked_ok(&[
            "modes",
            "--crank-angles",
            "0,90",
            "--count",
            "4",
            "--elements-per-link",
            elements,
        ]);
        let (header, rows) = csv(&out);
        assert_eq!(
            header,
            ["crank_angle_deg", "f1_Hz", "f2_Hz", "f3_Hz", "f4_Hz"]
        );
        assert_eq!(rows.len(), 2);
        for (row, angle) in rows.iter().zip(["0 deg", "90 deg"]) {
            assert!(row[1..].windows(2).all(|w| w[0] < w[1]), "{row:?}");
            let readme: Vec<f64> = readme_row(angle)[cell]
                .split(',')
                .map(|f| f.trim().parse().unwrap())
                .collect();
            for (f, r) in row[1..].iter().zip(&readme) {
                assert!(
                    (f - r).abs() <= 0.05 + 1e-9,
                    "{elements} el./link at {angle}: {f} Hz, README {r} Hz"
                );
            }
        }
    }
}

/// Holding the crank in another position changes the frequencies; `--count` sets the columns;
/// geometric stiffening at 600 rpm changes them (the kineto-static axial forces), at the
/// default 0 rpm it does not (no axial force at rest without gravity).
#[test]
fn modes_options() {
    let (out, _) = ked_ok(&["modes", "--crank-angles", "45", "--count", "2"]);
    let (header, rows) = csv(&out);
    assert_eq!(header.len(), 3);
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0][0], 45.0);
    let plain = ked_ok(&["modes", "--crank-angles", "45"]).0;
    let at_rest = ked_ok(&["modes", "--crank-angles", "45", "--geometric-stiffening"]).0;
    let fast = ked_ok(&[
        "modes",
        "--crank-angles",
        "45",
        "--geometric-stiffening",
        "--speed-rpm",
        "600",
    ])
    .0;
    let f1 = |text: &str| csv(text).1[0][1];
    assert_eq!(f1(&plain), f1(&at_rest));
    assert!((f1(&fast) - f1(&plain)).abs() > 1e-3 * f1(&plain));
    let out = ked_ok(&["modes", "--crank-angles", "0,90"]).0;
    assert_eq!(csv(&out).0.len(), 7, "6 frequencies by default");
}

/// At level exact the speed enters the modes through the tangent stiffness about the exact
/// quasi-static deflection: at rest the linear level's frequencies (K_T(0) = K, to
/// round-off), at 600 rpm higher ones (the benchmark at 4 elements per link: f2 by 6 %; the
/// figures themselves are checked against Exudyn's eigenvalues about its static deflection
/// by `scripts/compare-exudyn.sh --check`, README "Results"), and the speed does not move the
/// linear level's.
#[test]
fn exact_modes_follow_the_speed() {
    let modes = |level: &str, rpm: &str| {
        let (out, _) = ked_ok(&[
            "modes",
            "--elements-per-link",
            "4",
            "--crank-angles",
            "0",
            "--count",
            "4",
            "--level",
            level,
            "--speed-rpm",
            rpm,
        ]);
        csv(&out).1[0][1..].to_vec()
    };
    let linear = modes("linear", "0");
    assert_eq!(modes("linear", "600"), linear);
    for (f, l) in modes("exact", "0").iter().zip(&linear) {
        assert!(
            (f - l).abs() <= 1e-9 * l,
            "exact at rest {f} Hz, linear {l} Hz"
        );
    }
    let fast = modes("exact", "600");
    assert!(fast[0] > 1.005 * linear[0], "{fast:?} {linear:?}");
    assert!(fast[1] > 1.05 * linear[1], "{fast:?} {linear:?}");
}

// ---------------------------------------------------------------------------------------------
// convergence

/// `ked convergence`: a Markdown table whose cells are the README's (printed to 1e-4 MPa), and
/// the time step converges at second order: halving the step divides the change by 4.
#[test]
fn convergence_table() {
    let (out, err) = ked_ok(&[
        "convergence",
        "--elements",
        "1,2",
        "--steps",
        "360,720,1440",
        "--level",
        "linear",
    ]);
    let lines: Vec<&str> = out.lines().collect();
    assert!(
        lines[0].starts_with("Peak |rocker midspan stress| [MPa]") && lines[0].contains("600 rpm"),
        "{out}"
    );
    let header = lines
        .iter()
        .find(|l| l.starts_with("| elements per link"))
        .unwrap();
    assert_eq!(
        *header,
        "| elements per link | dofs | 360 steps/rev | 720 steps/rev | 1440 steps/rev |"
    );
    let rows: Vec<Vec<String>> = lines
        .iter()
        .filter(|l| l.starts_with("| 1 |") || l.starts_with("| 2 |"))
        .map(|l| {
            l.trim_matches('|')
                .split('|')
                .map(|c| c.trim().to_owned())
                .collect()
        })
        .collect();
    assert_eq!(rows.len(), 2, "{out}");
    for (row, dofs) in rows.iter().zip(["18", "36"]) {
        assert_eq!(row[1], dofs);
        let readme = readme_row(&row[0]);
        assert_eq!(readme[1], dofs);
        assert_eq!(row[2..5], readme[2..5], "README row {}", row[0]);
        let s: Vec<f64> = row[2..5].iter().map(|c| c.parse().unwrap()).collect();
        let ratio = (s[0] - s[1]) / (s[1] - s[2]);
        assert!(
            (ratio - 4.0).abs() < 0.3,
            "{} el./link: change ratio {ratio}",
            row[0]
        );
    }
    // One progress line per cell on stderr.
    assert_eq!(err.lines().filter(|l| l.contains(" MPa (")).count(), 6);
}

// ---------------------------------------------------------------------------------------------
// shapes

/// `ked shapes`: per crank angle and link the nodes (1 element: 3) with their rigid positions
/// (the closed-form four-bar: B and C from the circle intersection), the deformed ones with the
/// elastic displacement magnified by `--scale` (doubling it doubles the displacement), and the
/// shared joints in the same place on both links.
#[test]
fn shapes_positions_and_scale() {
    let run = |scale: &str| {
        let (out, _) = ked_ok(&seeded(&[
            "shapes",
            "--crank-angles",
            "0,90",
            "--scale",
            scale,
        ]));
        let mut lines = out.lines();
        assert_eq!(
            lines.next().unwrap(),
            "crank_angle_deg,link,node,x_m,y_m,rigid_x_m,rigid_y_m,scale"
        );
        lines
            .map(|l| {
                let c: Vec<&str> = l.split(',').collect();
                assert_eq!(c.len(), 8, "{l}");
                let n = |k: usize| c[k].parse::<f64>().unwrap();
                (
                    (n(0), c[1].to_owned(), c[2].parse::<usize>().unwrap()),
                    [n(3), n(4), n(5), n(6), n(7)],
                )
            })
            .collect::<Vec<_>>()
    };
    let five = run("5");
    let ten = run("10");
    assert_eq!(five.len(), 2 * 3 * 3);
    for ((key, a), (key10, b)) in five.iter().zip(&ten) {
        assert_eq!(key, key10);
        assert_eq!(a[4], 5.0);
        assert_eq!(b[4], 10.0);
        assert_eq!(
            [a[2], a[3]],
            [b[2], b[3]],
            "rigid positions independent of the scale"
        );
        for k in 0..2 {
            let (da, db) = (a[k] - a[k + 2], b[k] - b[k + 2]);
            assert!(
                (db - 2.0 * da).abs() <= 1e-9 + 1e-6 * db.abs(),
                "{key:?}: {da} and {db}"
            );
        }
    }
    let find = |angle: f64, link: &str, node: usize| {
        five.iter()
            .find(|(k, _)| k.0 == angle && k.1 == link && k.2 == node)
            .unwrap_or_else(|| panic!("no node {angle} {link} {node}"))
            .1
    };
    for angle in [0.0_f64, 90.0] {
        let theta = angle.to_radians();
        let b = [CRANK * theta.cos(), CRANK * theta.sin()];
        let v = [GROUND - b[0], -b[1]];
        let dist = v[0].hypot(v[1]);
        let along = (dist * dist + COUPLER * COUPLER - ROCKER * ROCKER) / (2.0 * dist);
        let height = (COUPLER * COUPLER - along * along).sqrt();
        let c = [
            b[0] + (along * v[0] - height * v[1]) / dist,
            b[1] + (along * v[1] + height * v[0]) / dist,
        ];
        let close = |p: [f64; 5], q: [f64; 2]| (p[2] - q[0]).hypot(p[3] - q[1]) < 1e-6;
        assert!(close(find(angle, "crank", 0), [0.0, 0.0]));
        assert!(close(find(angle, "crank", 2), b), "B at {angle}");
        assert!(close(find(angle, "coupler", 0), b));
        assert!(close(find(angle, "coupler", 2), c), "C at {angle}");
        assert!(close(find(angle, "rocker", 0), [GROUND, 0.0]));
        assert!(close(find(angle, "rocker", 2), c));
        // Joints: the same deformed position on both links; ground pivots do not move.
        let same = |p: [f64; 5], q: [f64; 5]| (p[0] - q[0]).hypot(p[1] - q[1]) < 1e-12;
        assert!(same(find(angle, "crank", 2), find(angle, "coupler", 0)));
        assert!(same(find(angle, "coupler", 2), find(angle, "rocker", 2)));
        let a = find(angle, "crank", 0);
        assert_eq!([a[0], a[1]], [0.0, 0.0]);
    }
}

// ---------------------------------------------------------------------------------------------
// steady: Floquet multipliers, integrators

/// The multipliers of the `largest Floquet multipliers:` line of stderr, as (re, im, |mu| as
/// printed).
fn floquet(stderr: &str) -> Vec<(f64, f64, f64)> {
    let line = stderr
        .lines()
        .find_map(|l| l.strip_prefix("largest Floquet multipliers: "))
        .unwrap_or_else(|| panic!("no multipliers in {stderr}"));
    line.split("), ")
        .map(|m| {
            let (z, modulus) = m.split_once(" (|mu| ").unwrap();
            let modulus: f64 = modulus.trim_end_matches(')').parse().unwrap();
            let z = z.strip_suffix('i').unwrap();
            let split = z[1..].find(['+', '-']).unwrap() + 1;
            (
                z[..split].parse().unwrap(),
                z[split..].parse().unwrap(),
                modulus,
            )
        })
        .collect()
}

/// README: "The undamped four-bar (`--beta 0`) is neutrally stable at 600 rpm: all Floquet
/// multipliers lie on the unit circle" (the seed's mesh and level here). The printed
/// multipliers have |mu| = 1 (from their real and imaginary parts, to the 4 printed decimals),
/// come in complex-conjugate pairs and the verdict is "marginal"; with the default damping all
/// lie inside (|mu| < 1) and the verdict is "asymptotically stable".
#[test]
fn floquet_multipliers_undamped_and_damped() {
    let (_, err) = ked_ok(&seeded(&[
        "steady",
        "--beta",
        "0",
        "--floquet",
        "-o",
        "/dev/null",
    ]));
    let multipliers = floquet(&err);
    assert_eq!(multipliers.len(), 6, "{err}");
    for &(re, im, modulus) in &multipliers {
        assert!((re.hypot(im) - 1.0).abs() < 2e-4, "{re}{im:+}i");
        assert!((modulus - 1.0).abs() < 1e-9, "|mu| {modulus}");
    }
    for pair in multipliers.chunks(2) {
        assert_eq!(pair[0].0, pair[1].0, "conjugate pair {pair:?}");
        assert_eq!(pair[0].1, -pair[1].1, "conjugate pair {pair:?}");
    }
    assert!(
        err.contains("parametric stability: marginal (|mu| = 1"),
        "{err}"
    );

    let (_, err) = ked_ok(&seeded(&["steady", "--floquet", "-o", "/dev/null"]));
    let multipliers = floquet(&err);
    assert!(!multipliers.is_empty());
    for &(re, im, _) in &multipliers {
        assert!(re.hypot(im) < 0.9, "damped: {re}{im:+}i");
    }
    assert!(
        err.contains("parametric stability: asymptotically stable (all |mu| < 1)"),
        "{err}"
    );
    // Without --floquet no multipliers are computed.
    let (_, err) = ked_ok(&["steady", "-o", "/dev/null"]);
    assert!(!err.contains("Floquet"), "{err}");
}

/// Long solves report their progress on standard error: a line every 10 marches of one
/// period, "  periodic steady state: 10 marches (0.062 s)", numbered 10, 20, ... up to the
/// marches made, with times that do not decrease; a solve of fewer marches (the seed's steady
/// state, 9) prints none. The exact level's shooting (10 marches on the 18 dofs) and the
/// Floquet estimate make more.
#[test]
fn long_solves_report_their_progress() {
    for (args, floquet) in [
        (seeded(&["steady", "--floquet", "-o", "/dev/null"]), true),
        (
            vec![
                "steady",
                "--elements-per-link",
                "1",
                "--level",
                "exact",
                "-o",
                "/dev/null",
            ],
            false,
        ),
    ] {
        let (_, err) = ked_ok(&args);
        let progress = |what: &str| -> Vec<(usize, f64)> {
            err.lines()
                .filter_map(|l| l.strip_prefix(&format!("  {what}: ")))
                .map(|rest| {
                    let (marches, time) = rest.split_once(" marches (").unwrap();
                    let time = time.strip_suffix(" s)").unwrap();
                    (marches.parse().unwrap(), time.parse().unwrap())
                })
                .collect()
        };
        let summary = err
            .lines()
            .find_map(|l| l.strip_prefix("periodic steady state: 18 dofs, "))
            .unwrap_or_else(|| panic!("no summary in {err}"));
        let marches: usize = summary.split_once(" marches").unwrap().0.parse().unwrap();
        let shooting = progress("periodic steady state");
        assert_eq!(shooting.len(), marches / 10, "{err}");
        let estimate = progress("Floquet multipliers");
        assert_eq!(!estimate.is_empty(), floquet, "{err}");
        for lines in [&shooting, &estimate] {
            for (k, &(count, _)) in lines.iter().enumerate() {
                assert_eq!(count, 10 * (k + 1), "{err}");
            }
            assert!(lines.windows(2).all(|w| w[0].1 <= w[1].1), "{err}");
        }
        if !floquet {
            assert!(marches >= 10, "{err}");
        }
    }
}

/// `--integrator generalized-alpha`: with rho_inf = 1 (alpha_m = alpha_f = 1/2, gamma = 1/2,
/// beta = 1/4: no numerical dissipation) the stress of the steady state is the trapezoidal
/// Newmark's; with rho_inf = 0.5 it damps the highest modes, so it differs, but both are
/// second-order accurate: the peak stays within 0.1 % of Newmark's at 1080 steps/rev (measured
/// 0.015 %).
#[test]
fn generalized_alpha_and_rho_inf() {
    let stress = |args: &[&str]| {
        let mut all = vec!["steady"];
        all.extend_from_slice(args);
        column(&ked_ok(&seeded(&all)).0, "rocker_midspan_stress_Pa")
    };
    let newmark = stress(&[]);
    let explicit_newmark = stress(&["--integrator", "newmark"]);
    assert_eq!(newmark, explicit_newmark);
    let neutral = stress(&["--integrator", "generalized-alpha", "--rho-inf", "1"]);
    let dissipative = stress(&["--integrator", "generalized-alpha", "--rho-inf", "0.5"]);
    let default_rho = stress(&["--integrator", "generalized-alpha"]);
    let scale = peak(&newmark);
    let gap = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
            / scale
    };
    assert_eq!(newmark.len(), 360);
    assert!(
        gap(&neutral, &newmark) < 1e-7,
        "{}",
        gap(&neutral, &newmark)
    );
    assert!(gap(&dissipative, &newmark) > 1e-6);
    assert!((peak(&dissipative) - scale).abs() < 1e-3 * scale);
    // rho_inf defaults to 0.9, between the two.
    assert_ne!(default_rho, dissipative);
    assert_ne!(default_rho, neutral);
    let explicit_default = stress(&["--integrator", "generalized-alpha", "--rho-inf", "0.9"]);
    assert_eq!(default_rho, explicit_default);
}

// ---------------------------------------------------------------------------------------------
// mechanism, export

/// `ked mechanism` prints the built-in description as JSON; fed back with `--mechanism` it gives
/// the built-in results bit for bit.
#[test]
fn mechanism_template_round_trips() {
    let dir = scratch("template");
    let (json, _) = ked_ok(&["mechanism"]);
    let value: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert!(value["links"].as_array().is_some_and(|l| l.len() == 3));
    let file = dir.join("fourbar.json");
    std::fs::write(&file, &json).unwrap();
    let file = file.to_str().unwrap();
    assert_eq!(
        ked_ok(&["steady", "--mechanism", file]).0,
        ked_ok(&["steady"]).0
    );
}

/// `ked export` writes the FMU and names it on stderr; `--model-identifier` renames the binary
/// inside and the model description's identifier; an invalid identifier is refused.
#[test]
fn export_with_a_model_identifier() {
    let dir = scratch("export");
    let fmu = dir.join("Renamed.fmu");
    let lib = library();
    let (_, err) = ked_ok(&[
        "export",
        "--library",
        &lib,
        "--model-identifier",
        "Renamed_4bar",
        "-o",
        fmu.to_str().unwrap(),
    ]);
    assert!(err.contains("model identifier Renamed_4bar"), "{err}");
    let mut archive = zip::ZipArchive::new(std::fs::File::open(&fmu).unwrap()).unwrap();
    let names: Vec<String> = archive
        .file_names()
        .map(|n| n.unwrap().into_owned())
        .collect();
    assert!(
        names
            .iter()
            .any(|n| n == "binaries/linux64/Renamed_4bar.so"),
        "{names:?}"
    );
    assert!(!names.iter().any(|n| n.contains("FourBarKED")), "{names:?}");
    let mut xml = String::new();
    std::io::Read::read_to_string(
        &mut archive.by_name("modelDescription.xml").unwrap(),
        &mut xml,
    )
    .unwrap();
    assert!(xml.contains("modelIdentifier=\"Renamed_4bar\""), "{xml}");

    let err = ked_fails(
        &[
            "export",
            "--library",
            &lib,
            "--model-identifier",
            "bad name",
            "-o",
            dir.join("bad.fmu").to_str().unwrap(),
        ],
        1,
    );
    assert!(
        err.contains("model identifier 'bad name' is not a valid C identifier"),
        "{err}"
    );
    assert!(!dir.join("bad.fmu").exists());
}

// ---------------------------------------------------------------------------------------------
// Error exits: the message names the file, the field or the option and the value.

#[test]
fn a_bad_mechanism_file() {
    let dir = scratch("bad mechanism");
    let unknown = dir.join("unknown.json");
    std::fs::write(&unknown, r#"{"bad": 1}"#).unwrap();
    let err = ked_fails(&["steady", "--mechanism", unknown.to_str().unwrap()], 1);
    assert!(err.starts_with("ked: error: "), "{err}");
    assert!(err.contains(unknown.to_str().unwrap()), "{err}");
    assert!(err.contains("unknown field `bad`"), "{err}");

    let truncated = dir.join("truncated.json");
    let (json, _) = ked_ok(&["mechanism"]);
    std::fs::write(&truncated, &json[..json.len() / 2]).unwrap();
    let err = ked_fails(&["modes", "--mechanism", truncated.to_str().unwrap()], 1);
    assert!(err.contains("mechanism JSON is invalid"), "{err}");

    let negative = dir.join("negative.json");
    let mut value: serde_json::Value = serde_json::from_str(&json).unwrap();
    value["materials"][0]["youngs_modulus"] = serde_json::json!(-1.0);
    std::fs::write(&negative, value.to_string()).unwrap();
    for command in ["steady", "modes", "shapes"] {
        let err = ked_fails(&[command, "--mechanism", negative.to_str().unwrap()], 1);
        assert!(
            err.contains(
                "youngs_modulus = -1 is invalid: must be a finite number greater than zero"
            ),
            "{command}: {err}"
        );
    }
    let err = ked_fails(
        &[
            "export",
            "--library",
            &library(),
            "--mechanism",
            negative.to_str().unwrap(),
            "-o",
            dir.join("x.fmu").to_str().unwrap(),
        ],
        1,
    );
    assert!(err.contains("youngs_modulus = -1"), "{err}");
    assert!(!dir.join("x.fmu").exists());
}

#[test]
fn a_missing_file_or_library() {
    let dir = scratch("missing");
    let missing = dir.join("nowhere.json");
    let err = ked_fails(&["steady", "--mechanism", missing.to_str().unwrap()], 1);
    assert!(
        err.contains(&format!("cannot read {}", missing.display())),
        "{err}"
    );
    let library = dir.join("libnowhere.so");
    let fmu = dir.join("x.fmu");
    let err = ked_fails(
        &[
            "export",
            "--library",
            library.to_str().unwrap(),
            "-o",
            fmu.to_str().unwrap(),
        ],
        1,
    );
    assert!(
        err.contains(&format!(
            "cannot read the FMU library {}",
            library.display()
        )),
        "{err}"
    );
    assert!(!fmu.exists());
}

/// Values the parser rejects (clap: exit code 2, the option and the value named) and values
/// the command rejects (exit code 1, the quantity and the value named).
#[test]
fn invalid_option_values() {
    let err = ked_fails(&["steady", "--integrator", "foo"], 2);
    assert!(
        err.contains("invalid value 'foo' for '--integrator <INTEGRATOR>'")
            && err.contains("newmark, generalized-alpha"),
        "{err}"
    );
    let err = ked_fails(&["steady", "--speed-rpm", "abc"], 2);
    assert!(
        err.contains("invalid value 'abc' for '--speed-rpm"),
        "{err}"
    );
    let err = ked_fails(&["export"], 2);
    assert!(err.contains("--output"), "{err}");
    let err = ked_fails(&["nonsense"], 2);
    assert!(err.contains("nonsense"), "{err}");

    let err = ked_fails(&["steady", "--steps-per-rev", "100"], 1);
    assert!(
        err.contains("--steps-per-rev 100 must be a positive multiple of 360"),
        "{err}"
    );
    let err = ked_fails(&["steady", "--elements-per-link", "0"], 1);
    assert!(
        err.contains("elements = 0 is invalid: must be between 1 and 512"),
        "{err}"
    );
}

/// `--rho-inf` outside [0, 1] (its help says "in [0, 1]"), or not a number, is an invalid
/// option value: exit code 2, the option and the value named, nothing computed.
#[test]
fn rho_inf_outside_0_1_is_refused() {
    for rho in ["2", "1.5", "-0.5", "nan"] {
        let output = ked(&[
            "steady",
            "--integrator",
            "generalized-alpha",
            &format!("--rho-inf={rho}"),
        ]);
        let stderr = String::from_utf8(output.stderr).unwrap();
        assert_eq!(output.status.code(), Some(2), "--rho-inf {rho}: {stderr}");
        assert!(
            stderr.contains("--rho-inf") && stderr.contains(rho),
            "{stderr}"
        );
        assert!(output.stdout.is_empty());
    }
}

/// The defaults (README, "Defaults"): every command meshes every link with 12 elements at
/// level stiffened (216 dofs for the benchmark); `--described-mesh` keeps the description's
/// counts (the benchmark's one element per link: 18 dofs); `--geometric-stiffening` is still
/// `--level stiffened`; `ked export` writes the default mesh as the start value of
/// `mesh.elements_per_link` and `--elements-per-link` another.
#[test]
fn defaults_are_the_default_mesh_at_level_stiffened() {
    let (default, err) = ked_ok(&["steady"]);
    assert!(err.contains("216 dofs"), "{err}");
    let explicit = ked_ok(&[
        "steady",
        "--elements-per-link",
        "12",
        "--level",
        "stiffened",
    ])
    .0;
    assert_eq!(default, explicit);
    let synonym = ked_ok(&["steady", "--geometric-stiffening"]).0;
    assert_eq!(default, synonym);
    let (described, err) = ked_ok(&["steady", "--described-mesh", "--level", "linear"]);
    assert!(err.contains("18 dofs"), "{err}");
    assert_eq!(described, ked_ok(&seeded(&["steady"])).0);
    let err = ked_fails(
        &["steady", "--described-mesh", "--elements-per-link", "2"],
        2,
    );
    assert!(err.contains("--described-mesh"), "{err}");

    let dir = scratch("default mesh");
    let start = |args: &[&str]| {
        let fmu = dir.join("default.fmu");
        let lib = library();
        let mut all = vec!["export", "--library", &lib, "-o", fmu.to_str().unwrap()];
        all.extend_from_slice(args);
        ked_ok(&all);
        let file = std::fs::File::open(&fmu).unwrap();
        let mut zip = zip::ZipArchive::new(file).unwrap();
        let mut xml = String::new();
        std::io::Read::read_to_string(&mut zip.by_name("modelDescription.xml").unwrap(), &mut xml)
            .unwrap();
        let at = xml.find("name=\"mesh.elements_per_link\"").unwrap();
        let tail = &xml[at..];
        let from = tail.find("start=\"").unwrap() + 7;
        tail[from..from + tail[from..].find('"').unwrap()].to_owned()
    };
    assert_eq!(start(&[]), "12");
    assert_eq!(start(&["--elements-per-link", "3"]), "3");
    assert_eq!(start(&["--described-mesh"]), "1");
}
