//! `haltere forces` on the embedded vehicles and on measured (Fourier, table) kinematics.

use std::process::Command;

use serde_json::Value;

fn forces(args: &[&str]) -> Value {
    let out = Command::new(env!("CARGO_BIN_EXE_haltere"))
        .arg("forces")
        .args(args)
        .output()
        .expect("the binary runs");
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

fn ratio(v: &Value) -> f64 {
    v["mean_vertical_force_over_weight"]
        .as_f64()
        .expect("ratio")
}

const MALE: &str = include_str!("../../../vehicles/drosophila-male.toml");
const SINUSOID: &str = r#"stroke = { program = "sinusoid" }"#;

/// The male vehicle with its stroke line replaced, written to a fresh temporary file.
fn male_with(name: &str, stroke: &str, extra: &str) -> std::path::PathBuf {
    assert!(MALE.contains(SINUSOID));
    let text = MALE.replacen(SINUSOID, &format!("{stroke}\n{extra}"), 1);
    let dir = std::env::temp_dir().join(format!("haltere-forces-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join(name);
    std::fs::write(&path, text).expect("write vehicle");
    path
}

#[test]
fn every_embedded_vehicle_reports_its_forces() {
    for name in ["drosophila-male", "drosophila-female", "calliphora"] {
        let v = forces(&["--vehicle", name, "--json", "--time-steps", "64"]);
        let w = v["weight_n"].as_f64().expect("weight");
        let fz = v["mean"]["total"]["stability"]["force_n"][2]
            .as_f64()
            .expect("Z");
        // The ratio is -Z / weight by definition (to rounding).
        assert!((ratio(&v) + fz / w).abs() < 1e-12, "{name}");
        assert!(ratio(&v) > 0.0, "{name}: lift must be upward");
    }
}

#[test]
fn a_fourier_sinusoid_gives_the_classic_forces_and_a_table_runs() {
    // A Fourier stroke of one cosine term of 77.08 deg is eq 3.1 at the file's Phi, so the
    // forces agree with the sinusoid's to rounding of the program (1e-12 relative).
    let classic = forces(&[
        "--vehicle",
        "drosophila-male",
        "--json",
        "--time-steps",
        "64",
    ]);
    let fourier = male_with(
        "fourier.toml",
        r#"stroke = { program = "fourier", mean_deg = 0.0, cos_deg = [77.08], sin_deg = [0.0] }"#,
        "",
    );
    let f = forces(&[
        "--vehicle",
        fourier.to_str().expect("utf8"),
        "--json",
        "--time-steps",
        "64",
    ]);
    let (a, b) = (ratio(&classic), ratio(&f));
    assert!((a - b).abs() < 1e-12 * a, "{a} vs {b}");
    // A measured table stroke with a Fourier deviation: runs, finite, and the deviation moves
    // the mean force (a figure-of-eight of 10 deg changes it by far more than rounding).
    let knots = 24;
    let phase: Vec<String> = (0..knots)
        .map(|k| format!("{}", k as f64 / knots as f64))
        .collect();
    let angle: Vec<String> = (0..knots)
        .map(|k| {
            format!(
                "{}",
                77.08 * (2.0 * std::f64::consts::PI * k as f64 / knots as f64).cos()
            )
        })
        .collect();
    let table = format!(
        "stroke = {{ program = \"table\", phase = [{}], angle_deg = [{}] }}",
        phase.join(", "),
        angle.join(", ")
    );
    let t = male_with("table.toml", &table, "");
    let t_ratio = ratio(&forces(&["--vehicle", t.to_str().expect("utf8"), "--json"]));
    // 24 knots of a cosine: the spline errs by ~ (2 pi / 24)^4 / 384 ~ 1e-5 of the stroke,
    // and the lift by a few times that.
    assert!((t_ratio - a).abs() < 1e-3 * a, "{t_ratio} vs {a}");
    let dev = male_with(
        "deviation.toml",
        &table,
        r#"deviation = { program = "fourier", mean_deg = 0.0, cos_deg = [0.0, 10.0], sin_deg = [0.0, 0.0] }"#,
    );
    let d_ratio = ratio(&forces(&[
        "--vehicle",
        dev.to_str().expect("utf8"),
        "--json",
    ]));
    assert!(
        d_ratio.is_finite() && (d_ratio - t_ratio).abs() > 1e-4 * a,
        "{d_ratio}"
    );
}

#[test]
fn csv_has_unit_bearing_headers_and_one_row_per_sample() {
    let dir = std::env::temp_dir().join(format!("haltere-forces-csv-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("forces.csv");
    let _ = std::fs::remove_file(&path);
    let out = Command::new(env!("CARGO_BIN_EXE_haltere"))
        .args([
            "forces",
            "--vehicle",
            "calliphora",
            "--time-steps",
            "40",
            "-o",
        ])
        .arg(&path)
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&path).expect("csv");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    assert_eq!(header.len(), 2 + 3 * 3 * 6);
    assert_eq!(header[0], "t_s");
    assert!(
        header[2..]
            .iter()
            .all(|h| h.ends_with("_N") || h.ends_with("_N_m"))
    );
    assert_eq!(lines.count(), 40);
}
