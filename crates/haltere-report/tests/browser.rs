//! The report in a real browser: headless Chromium loads `index.html` from disk with a
//! status filter in the address, runs the page's script, and dumps the DOM. The script must
//! have run without an error, show exactly the rows of that status that `results.json`
//! counts, and no table cell may read NaN or undefined.
//!
//! Chromium is found as `$HALTERE_CHROMIUM`, else `chromium`, `chromium-browser` or
//! `google-chrome` on the PATH. Without one the test says so and passes, unless
//! `HALTERE_REQUIRE_BROWSER=1` (set by `.ci/run`, which installs Debian's chromium), where a
//! missing browser fails it.

use std::path::{Path, PathBuf};
use std::process::Command;

use haltere_report::{Comparison, PoleComparison, Results, StudyResult, Tolerance};
use num_complex::Complex64;
use serde_json::Value;

fn chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("HALTERE_CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    for dir in std::env::split_paths(&path) {
        for name in ["chromium", "chromium-browser", "google-chrome"] {
            let p = dir.join(name);
            if p.is_file() {
                return Some(p);
            }
        }
    }
    None
}

/// Every role and status, a long reason, an infinity, a published zero and pole sets.
fn sample() -> Results {
    let mut a = StudyResult::new("ch0-demo", "Demo", 0);
    let cr = || Tolerance::cramer_rao(4.0);
    a.compare(Comparison::new("g/match", "T", "1/s", -12.0, -12.3, cr()));
    a.compare(Comparison::new("g/same", "T", "1/s", -15.0, -12.3, cr()).because("a little off"));
    a.compare(
        Comparison::new("g/three_x", "T", "1/s", -36.9, -12.3, cr()).because("word ".repeat(50)),
    );
    a.compare(Comparison::new("g/sign", "T", "1/s", 12.3, -12.3, cr()).because("wrong sign"));
    a.compare(
        Comparison::new(
            "g/inf",
            "T",
            "dB",
            5.0,
            f64::INFINITY,
            Tolerance::rel(0.15, "t"),
        )
        .because("crossover on one side"),
    );
    a.compare(Comparison::not_reproduced(
        "g/none",
        "T",
        "",
        1.0,
        "needs a fit",
    ));
    a.compare(
        Comparison::new(
            "g/calib",
            "T",
            "1/s^2",
            -4660.6,
            -4660.0,
            Tolerance::rel(0.1, "t"),
        )
        .calibration_target("hinge offset dz"),
    );
    let p = [Complex64::new(-1.0, 2.0), Complex64::new(-1.0, -2.0)];
    a.compare_poles(
        PoleComparison::new("poles/printed", "eq 0", &p, &p, 0.01, "t").reference_check(),
    );
    let q = [Complex64::new(1.0, 2.0), Complex64::new(1.0, -2.0)];
    a.compare_poles(PoleComparison::new("poles/ours", "eq 0", &q, &p, 0.1, "t").because("rhp"));
    let mut b = StudyResult::new("ch9-other", "Other", 9);
    b.compare(
        Comparison::new(
            "h/zero",
            "T",
            "1/s",
            0.3,
            0.0,
            Tolerance::rel(0.1, "t").with_zero_floor(0.05, "t"),
        )
        .because("published zero"),
    );
    b.compare(Comparison::new("h/sign2", "T", "1/s", -1.0, 2.0, cr()).because("sign"));
    Results::new("0.0.0", "embedded", vec![a, b])
}

/// The DOM after the page's script ran, with `fragment` in the address.
fn dump(browser: &Path, page: &Path, fragment: &str, profile: &Path) -> String {
    let url = format!("file://{}#{fragment}", page.display());
    let out = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--allow-file-access-from-files",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg("--dump-dom")
        .arg(&url)
        .output()
        .expect("chromium starts");
    assert!(
        out.status.success(),
        "chromium failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("UTF-8 DOM")
}

/// The value of attribute `name` on the `<body>` tag.
fn body_attr(dom: &str, name: &str) -> Option<String> {
    let start = dom.find("<body")?;
    let tag = &dom[start..start + dom[start..].find('>')?];
    let key = format!("{name}=\"");
    let i = tag.find(&key)? + key.len();
    Some(tag[i..i + tag[i..].find('"')?].to_string())
}

/// The text of every `<td>` cell.
fn cells(dom: &str) -> Vec<&str> {
    dom.split("<td")
        .skip(1)
        .filter_map(|c| c.split_once('>').map(|(_, rest)| rest))
        .map(|c| c.split("</td>").next().unwrap_or(""))
        .collect()
}

#[test]
fn the_report_filters_by_status_in_a_real_browser() {
    let Some(browser) = chromium() else {
        if std::env::var("HALTERE_REQUIRE_BROWSER").as_deref() == Ok("1") {
            panic!("HALTERE_REQUIRE_BROWSER=1 but no chromium was found");
        }
        eprintln!("skipped: no chromium on PATH (set HALTERE_CHROMIUM)");
        return;
    };
    let dir = std::env::temp_dir().join(format!("haltere-browser-{}", std::process::id()));
    let profile = dir.join("profile");
    std::fs::create_dir_all(&profile).expect("temp dir");
    let results = sample();
    let page = dir.join("index.html");
    std::fs::write(&page, haltere_report::html::render(&results)).expect("write page");
    std::fs::write(dir.join("results.json"), results.to_json_string()).expect("write json");
    // The counts come from the file, as a reader of results.json would take them.
    let json: Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("results.json")).expect("read json"),
    )
    .expect("JSON");
    let counts = &json["summary"]["counts"];
    let of_status = |s: &str| -> u64 {
        ["computed", "calibration_target", "reference_check"]
            .iter()
            .map(|r| counts[r][s].as_u64().expect("a count"))
            .sum()
    };
    let total: u64 = [
        "matches",
        "same_sign",
        "magnitude_differs",
        "differs",
        "not_reproduced",
    ]
    .iter()
    .map(|s| of_status(s))
    .sum();
    let differs = of_status("differs");
    assert!(differs >= 3, "the sample has differs rows: {differs}");
    for (fragment, expected) in [
        ("", total),
        ("status=differs", differs),
        ("status=magnitude_differs", of_status("magnitude_differs")),
        (
            "role=computed&status=matches",
            counts["computed"]["matches"].as_u64().expect("a count"),
        ),
        ("study=ch9-other", 2),
    ] {
        let dom = dump(&browser, &page, fragment, &profile);
        assert_eq!(
            body_attr(&dom, "data-script").as_deref(),
            Some("ok"),
            "#{fragment}: the script did not run cleanly: {:?}",
            body_attr(&dom, "data-script-error")
        );
        let shown: u64 = body_attr(&dom, "data-visible-rows")
            .and_then(|n| n.parse().ok())
            .unwrap_or_else(|| panic!("#{fragment}: no data-visible-rows"));
        assert_eq!(shown, expected, "#{fragment}");
        // The hidden rows are hidden in the DOM, not removed.
        let rows = dom.matches("data-status=\"").count() as u64;
        assert_eq!(rows, total, "#{fragment}: every row is still in the table");
        for c in cells(&dom) {
            assert!(
                !c.contains("NaN") && !c.contains("undefined"),
                "#{fragment}: a cell reads {c:?}"
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
