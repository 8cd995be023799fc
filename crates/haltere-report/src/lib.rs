//! Published numbers against computed ones, `results.json`, and the HTML report.
//!
//! This crate knows nothing of insects: a study hands it numbers and pole sets with keys,
//! sources and tolerances ([`compare`]), figures ([`plot`]), and it writes the results file
//! ([`results`]) and the report ([`html`]).
//!
//! # `results.json`, schema `haltere-results` version 1
//!
//! ```text
//! {
//!   "schema": "haltere-results",        always this string
//!   "schema_version": 1,                bumped when a field is renamed or removed
//!   "haltere_version": "0.1.0",
//!   "published_file": "path of published.toml",
//!   "summary": { "studies_ok": n, "studies_failed": n,
//!                "by_status": { "matches": n, "same sign and structure": n,
//!                               "differs": n, "not reproduced": n } },
//!   "studies": [ {
//!     "name": "ch3-hover-longitudinal", "title": "...", "chapter": 3,
//!     "status": "ok" | "failed", "error": null | "error chain",
//!     "comparisons": [ {
//!       "key": "<study>/<group>/<name>",   stable; the diff key
//!       "source": "Table 3.5", "unit": "1/s",
//!       "ours": number | null,             null when not reproduced
//!       "theirs": number,
//!       "difference": ours - theirs | null,
//!       "relative_difference": (ours - theirs)/|theirs| | null,
//!       "tolerance": {"kind": "relative", "rel": r, "abs": a}
//!                  | {"kind": "cramer_rao", "std_percent": s},
//!       "status": "matches" | "same_sign" | "differs" | "not_reproduced",
//!       "reason": null | "why it differs or is not reproduced" } ],
//!     "poles": [ {
//!       "key": "<study>/poles/<name>", "source": "eq 3.32",
//!       "ours": [[re, im], ...], "theirs": [[re, im], ...],      rad/s
//!       "ours_counts":   {"stable_real", "unstable_real", "stable_complex", "unstable_complex"},
//!       "theirs_counts": {...},
//!       "nearest_relative_distance": [d per published pole],
//!       "tolerance_rel": t, "status": ..., "reason": ... } ],
//!     "numbers": { "<study>/<key>": number },   our numbers without a published counterpart
//!     "figures": [ {"file": "<study>-<name>.svg", "caption": "..."} ],
//!     "notes": [ "..." ] } ]
//! }
//! ```
//!
//! Objects are written with sorted `numbers` keys and studies, comparisons and poles in run
//! order, so two runs of the same program give identical files and a later run can be diffed
//! key by key. Non-finite numbers are written as `null` (and read back as NaN by
//! [`Results::from_json_str`]), except in `numbers`, which leaves them out.

pub mod compare;
pub mod fuzz_entry;
pub mod html;
pub mod plot;
pub mod results;

pub use compare::{Comparison, PoleComparison, PoleCounts, Status, Tolerance};
pub use results::{ReadError, Results, StudyResult, StudyStatus};

/// The terminal summary: one line per study with its status counts.
pub fn terminal_summary(results: &Results) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<26} {:>7} {:>8} {:>10} {:>8} {:>14}",
        "study", "status", "matches", "same sign", "differs", "not reproduced"
    );
    for st in &results.studies {
        let n = |x: Status| {
            st.comparisons.iter().filter(|c| c.status == x).count()
                + st.poles.iter().filter(|p| p.status == x).count()
        };
        let _ = writeln!(
            s,
            "{:<26} {:>7} {:>8} {:>10} {:>8} {:>14}",
            st.name,
            match st.status {
                StudyStatus::Ok => "ok",
                StudyStatus::Failed => "FAILED",
            },
            n(Status::Matches),
            n(Status::SameSign),
            n(Status::Differs),
            n(Status::NotReproduced)
        );
        if let Some(e) = &st.error {
            let _ = writeln!(s, "    error: {e}");
        }
    }
    let b = &results.summary.by_status;
    let g = |k: Status| b.get(k.label()).copied().unwrap_or(0);
    let _ = writeln!(
        s,
        "{:<26} {:>7} {:>8} {:>10} {:>8} {:>14}",
        "total",
        format!("{}/{}", results.summary.studies_ok, results.studies.len()),
        g(Status::Matches),
        g(Status::SameSign),
        g(Status::Differs),
        g(Status::NotReproduced)
    );
    s
}
