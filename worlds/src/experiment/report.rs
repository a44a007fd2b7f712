//! The report as Markdown: the table beside the thesis's, the alternative denominators, the
//! sweep and the timings.

use super::metrics::{column, label};
use super::{MetricResult, Report};

/// Planner rows of the table, in the thesis's order.
pub const PLANNERS: [&str; 4] = ["none", "LTS", "ITP", "JNST"];

/// The thesis's Table "metrics_n_lp" (% bad edges remaining, 3-link arm, 20,000 nodes,
/// k = 10): rows none, LTS, ITP, JNST; columns Img L2, RP L2, theta-G, ITP L2, ST-H.
pub const THESIS_TABLE: [[f64; 5]; 4] = [
    [10.59, 10.79, 1.25, 0.39, 0.55],
    [9.18, 9.34, 0.43, 0.09, 0.19],
    [7.97, 8.11, 0.17, 0.11, 0.12],
    [9.58, 9.74, 0.16, 0.12, 0.12],
];

fn fmt_opt(x: Option<f64>) -> String {
    x.map_or("-".to_string(), |v| format!("{v:.2}"))
}

/// One Markdown table with a row per planner and, per metric, the two columns `labels`
/// filled by `cells(metric, planner row)`.
fn planner_table(
    s: &mut String,
    r: &Report,
    labels: (&str, &str),
    cells: impl Fn(&MetricResult, usize) -> (String, String),
) {
    use std::fmt::Write as _;
    let mut head = "| planner |".to_string();
    let mut rule = "|---|".to_string();
    for m in &r.table {
        let _ = write!(head, " {} {} | {} |", label(&m.metric), labels.0, labels.1);
        rule.push_str("---|---|");
    }
    let _ = writeln!(s, "{head}\n{rule}");
    for (row, name) in PLANNERS.iter().enumerate() {
        let mut line = format!("| {name} |");
        for m in &r.table {
            let (a, b) = cells(m, row);
            let _ = write!(line, " {a} | {b} |");
        }
        let _ = writeln!(s, "{line}");
    }
}

/// The report as Markdown: our table beside the thesis's, the alternative denominators, the
/// sweep and the timings.
pub fn format_report(r: &Report) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "% bad edges remaining (of the edges the planner keeps), {} images ({} free), k = {}, k-NN on {:?} nodes",
        r.images, r.free, r.k, r.knn_on
    );
    let _ = writeln!(s);
    planner_table(&mut s, r, ("ours", "thesis"), |m, row| {
        (
            fmt_opt(m.pct_of_kept(row)),
            format!(
                "{:.2}",
                THESIS_TABLE[row][column(&m.metric).expect("a column of the table")]
            ),
        )
    });
    let _ = writeln!(
        s,
        "\nSame, as % of all edges before the planner (bad and kept / all), and % of good edges rejected:\n"
    );
    planner_table(&mut s, r, ("bad/all", "good rejected"), |m, row| {
        (
            fmt_opt(m.pct_of_all(row)),
            fmt_opt(m.pct_good_rejected(row)),
        )
    });
    let _ = writeln!(s, "\nEdges (free-free) and bad edges per metric: ");
    for m in &r.table {
        let _ = writeln!(
            s,
            "- {}: {} edges, {} bad, of which {} have an end the gold standard finds colliding",
            label(&m.metric),
            m.edges,
            m.bad,
            m.bad_at_ends
        );
    }
    let _ = writeln!(
        s,
        "\nFraction of unsafe edges (%) against the number of images (no local planner):\n"
    );
    let mut head = "| images | free |".to_string();
    let mut rule = "|---|---|".to_string();
    if let Some(p) = r.sweep.first() {
        for (m, _, _) in &p.per_metric {
            let _ = write!(head, " {} |", label(m));
            rule.push_str("---|");
        }
    }
    let _ = writeln!(s, "{head}\n{rule}");
    for p in &r.sweep {
        let mut line = format!("| {} | {} |", p.images, p.free);
        for &(_, e, b) in &p.per_metric {
            let _ = write!(
                line,
                " {} |",
                if e == 0 {
                    "-".to_string()
                } else {
                    format!("{:.2}", 100.0 * b as f64 / e as f64)
                }
            );
        }
        let _ = writeln!(s, "{line}");
    }
    let _ = writeln!(s, "\nTimings:");
    for (name, secs) in &r.timings {
        let _ = writeln!(s, "- {name}: {secs:.1} s");
    }
    s
}
