//! The self-contained `index.html`: summary, then each study's comparisons, pole
//! structures, figures (inline SVG) and notes. No scripts, no external resources.

use std::fmt::Write as _;

use crate::compare::{Comparison, PoleCounts, Status};
use crate::results::{Results, StudyStatus};

/// Escapes text for HTML.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A number to 4 significant figures, or "-".
pub fn fmt_num(x: Option<f64>) -> String {
    match x {
        None => "-".into(),
        Some(0.0) => "0".into(),
        Some(v) if v.abs() >= 1e5 || v.abs() < 1e-3 => format!("{v:.3e}"),
        Some(v) => {
            let digits = (3 - v.abs().log10().floor() as i32).max(0) as usize;
            format!("{v:.digits$}")
        }
    }
}

fn class(s: Status) -> &'static str {
    match s {
        Status::Matches => "ok",
        Status::SameSign => "sign",
        Status::Differs => "bad",
        Status::NotReproduced => "none",
    }
}

fn counts(c: &PoleCounts) -> String {
    format!(
        "{} stable real, {} unstable real, {} stable complex, {} unstable complex",
        c.stable_real, c.unstable_real, c.stable_complex, c.unstable_complex
    )
}

fn comparison_row(h: &mut String, c: &Comparison) {
    let rel = c
        .relative_difference
        .map(|r| format!("{:+.1} %", 100.0 * r));
    let tol = match c.tolerance {
        crate::compare::Tolerance::Relative { rel, abs } if abs > 0.0 => {
            format!("{:.0} % or {abs:e}", rel * 100.0)
        }
        crate::compare::Tolerance::Relative { rel, .. } => format!("{:.1} %", rel * 100.0),
        crate::compare::Tolerance::CramerRao { std_percent } => {
            format!("2 &sigma; CR ({std_percent} %)")
        }
    };
    let _ = writeln!(
        h,
        "<tr class=\"{}\"><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
        class(c.status),
        escape(&c.key),
        escape(&c.source),
        escape(&c.unit),
        fmt_num(c.ours),
        fmt_num(Some(c.theirs)),
        rel.unwrap_or_else(|| "-".into()),
        if c.status == Status::NotReproduced {
            "-".into()
        } else {
            tol
        },
        c.status.label(),
        escape(c.reason.as_deref().unwrap_or("")),
    );
}

const STYLE: &str = "body{font-family:sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222}\
table{border-collapse:collapse;margin:1em 0;font-size:90%}td,th{border:1px solid #ccc;padding:3px 6px;text-align:left;vertical-align:top}\
tr.ok td:nth-child(8){background:#d8f0d8}tr.sign td:nth-child(8){background:#f6efc8}tr.bad td:nth-child(8){background:#f4cccc}tr.none td:nth-child(8){background:#e4e4e4}\
figure{display:inline-block;margin:0.5em}figcaption{font-size:90%;max-width:600px}.failed{color:#a00}";

/// The report as one HTML document, figures inline.
pub fn render(results: &Results) -> String {
    let mut h = String::new();
    let _ = writeln!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>haltere: reproduction report</title><style>{STYLE}</style></head><body>"
    );
    let _ = writeln!(
        h,
        "<h1>Reproduction of Faruque (2011), <i>Control-Oriented Reduced Order Modeling of Dipteran Flapping Flight</i></h1>\
         <p>haltere {}, against the published numbers <code>{}</code>. Every number is also in <code>results.json</code> (schema {} v{}).</p>",
        escape(&results.haltere_version),
        escape(&results.published_file),
        crate::results::SCHEMA,
        crate::results::SCHEMA_VERSION
    );
    let _ = writeln!(
        h,
        "<h2>Summary</h2><table><tr><th>study</th><th>status</th>{}</tr>",
        Status::ALL
            .iter()
            .map(|s| format!("<th>{}</th>", s.label()))
            .collect::<String>()
    );
    for st in &results.studies {
        let n = |s: Status| {
            st.comparisons.iter().filter(|c| c.status == s).count()
                + st.poles.iter().filter(|p| p.status == s).count()
        };
        let status = match st.status {
            StudyStatus::Ok => "ran".to_string(),
            StudyStatus::Failed => format!(
                "<span class=\"failed\">failed: {}</span>",
                escape(st.error.as_deref().unwrap_or(""))
            ),
        };
        let _ = writeln!(
            h,
            "<tr><td><a href=\"#{0}\">{0}</a></td><td>{1}</td>{2}</tr>",
            escape(&st.name),
            status,
            Status::ALL
                .iter()
                .map(|s| format!("<td>{}</td>", n(*s)))
                .collect::<String>()
        );
    }
    let _ = writeln!(h, "</table>");
    let _ = writeln!(
        h,
        "<p>Status: <b>matches</b> = within the published Cramer-Rao bound (2 &sigma;) or the stated \
         relative tolerance; <b>same sign and structure</b> = outside it but of the published sign \
         (numbers) or with the published pole structure (pole sets); <b>differs</b> = opposite sign or \
         different pole structure; <b>not reproduced</b> = not computed yet, with the reason.</p>"
    );
    for st in &results.studies {
        let _ = writeln!(
            h,
            "<h2 id=\"{0}\">Chapter {1}: {2} <small>(<code>{0}</code>)</small></h2>",
            escape(&st.name),
            st.chapter,
            escape(&st.title)
        );
        if let Some(e) = &st.error {
            let _ = writeln!(
                h,
                "<p class=\"failed\">This study failed: {}</p>",
                escape(e)
            );
        }
        for note in &st.notes {
            let _ = writeln!(h, "<p>{}</p>", escape(note));
        }
        if !st.comparisons.is_empty() {
            let _ = writeln!(
                h,
                "<table><tr><th>key</th><th>source</th><th>unit</th><th>ours</th><th>published</th><th>difference</th><th>tolerance</th><th>status</th><th>reason</th></tr>"
            );
            for c in &st.comparisons {
                comparison_row(&mut h, c);
            }
            let _ = writeln!(h, "</table>");
        }
        if !st.poles.is_empty() {
            let _ = writeln!(
                h,
                "<table><tr><th>pole set</th><th>source</th><th>ours (rad/s)</th><th>published (rad/s)</th><th>structure ours / published</th><th>largest distance</th><th>status</th><th>reason</th></tr>"
            );
            for p in &st.poles {
                let show = |v: &[[f64; 2]]| {
                    v.iter()
                        .map(|z| format!("{} {:+}i", fmt_num(Some(z[0])), fmt_num(Some(z[1]))))
                        .collect::<Vec<_>>()
                        .join("<br>")
                };
                let worst = p
                    .nearest_relative_distance
                    .iter()
                    .copied()
                    .fold(0.0, f64::max);
                let _ = writeln!(
                    h,
                    "<tr class=\"{}\"><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}<br>{}</td><td>{:.1} %</td><td>{}</td><td>{}</td></tr>",
                    class(p.status),
                    escape(&p.key),
                    escape(&p.source),
                    show(&p.ours),
                    show(&p.theirs),
                    counts(&p.ours_counts),
                    counts(&p.theirs_counts),
                    100.0 * worst,
                    p.status.label(),
                    escape(p.reason.as_deref().unwrap_or(""))
                );
            }
            let _ = writeln!(h, "</table>");
        }
        for f in &st.figures {
            let _ = writeln!(
                h,
                "<figure>{}<figcaption>{} (<a href=\"{}\">{}</a>)</figcaption></figure>",
                f.svg,
                escape(&f.caption),
                escape(&f.file),
                escape(&f.file)
            );
        }
    }
    let _ = writeln!(h, "</body></html>");
    h
}
