//! results.json keeps its documented shape: field names, status spellings, and a lossless
//! round trip, so later runs can be diffed against earlier ones.

use haltere_report::{Comparison, PoleComparison, Results, StudyResult, Tolerance};
use num_complex::Complex64;
use serde_json::Value;

fn sample() -> Results {
    let mut s = StudyResult::new("ch0-demo", "Demo", 0);
    s.compare(Comparison::new(
        "group/x",
        "Table 0",
        "1/s",
        -4.0,
        -4.2,
        Tolerance::CramerRao { std_percent: 4.0 },
    ));
    s.compare(Comparison::not_reproduced(
        "group/y",
        "eq 0",
        "",
        1.0,
        "needs identification",
    ));
    let p = [Complex64::new(-1.0, 2.0), Complex64::new(-1.0, -2.0)];
    s.compare_poles(PoleComparison::new("poles/z", "eq 0", &p, &p, 0.01));
    s.number("extra", 3.5);
    s.figure("poles", "caption", "<svg></svg>".into());
    let failed = StudyResult::failed("ch9-broken", "Broken", 9, "no such vehicle".into());
    Results::new("0.1.0", "published.toml", vec![s, failed])
}

fn keys(v: &Value) -> Vec<String> {
    let mut k: Vec<String> = v.as_object().expect("object").keys().cloned().collect();
    k.sort();
    k
}

#[test]
fn field_names_are_the_documented_ones() {
    let v: Value = serde_json::from_str(&sample().to_json_string()).expect("valid JSON");
    assert_eq!(
        keys(&v),
        [
            "haltere_version",
            "published_file",
            "schema",
            "schema_version",
            "studies",
            "summary"
        ]
    );
    assert_eq!(v["schema"], "haltere-results");
    assert_eq!(v["schema_version"], 1);
    let st = &v["studies"][0];
    assert_eq!(
        keys(st),
        [
            "chapter",
            "comparisons",
            "error",
            "figures",
            "name",
            "notes",
            "numbers",
            "poles",
            "status",
            "title"
        ]
    );
    assert_eq!(
        keys(&st["comparisons"][0]),
        [
            "difference",
            "key",
            "ours",
            "reason",
            "relative_difference",
            "source",
            "status",
            "theirs",
            "tolerance",
            "unit"
        ]
    );
    assert_eq!(st["comparisons"][0]["key"], "ch0-demo/group/x");
    assert_eq!(st["comparisons"][0]["status"], "matches");
    assert_eq!(st["comparisons"][0]["tolerance"]["kind"], "cramer_rao");
    assert_eq!(st["comparisons"][1]["status"], "not_reproduced");
    assert!(st["comparisons"][1]["ours"].is_null());
    assert_eq!(
        keys(&st["poles"][0]),
        [
            "key",
            "nearest_relative_distance",
            "ours",
            "ours_counts",
            "reason",
            "source",
            "status",
            "theirs",
            "theirs_counts",
            "tolerance_rel"
        ]
    );
    assert_eq!(st["poles"][0]["ours_counts"]["stable_complex"], 2);
    assert_eq!(st["numbers"]["ch0-demo/extra"], 3.5);
    assert_eq!(keys(&st["figures"][0]), ["caption", "file"]);
    assert_eq!(st["figures"][0]["file"], "ch0-demo-poles.svg");
    assert_eq!(v["studies"][1]["status"], "failed");
    assert_eq!(v["summary"]["studies_failed"], 1);
    assert_eq!(v["summary"]["by_status"]["matches"], 2);
    assert_eq!(v["summary"]["by_status"]["not reproduced"], 1);
}

#[test]
fn round_trip_is_lossless_and_deterministic() {
    let r = sample();
    let text = r.to_json_string();
    let mut back: Results = serde_json::from_str(&text).expect("parses");
    // SVG text is not part of results.json
    let mut expected = r.clone();
    expected.studies[0].figures[0].svg.clear();
    back.studies[0].figures[0].svg.clear();
    assert_eq!(back, expected);
    assert_eq!(back.to_json_string(), text);
}
