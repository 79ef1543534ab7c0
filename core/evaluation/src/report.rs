//! `report.md` and `results.csv` from the stored trials: the success table in the paper's
//! layout with its numbers beside each cell, execution times, efficiency, the filter ablation,
//! success against the inference rate, and the end reasons per cell.

use crate::grid::{Cell, units_of};
use crate::paper;
use crate::stats::Stats;
use crate::store::{self, Meta, Row, TrialRecord};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::PathBuf;

/// A report row: the cells of one (policy, variant, rate, filter), per object.
pub struct ReportRow<'a> {
    /// `DF1 f32 503.8 Hz ds`.
    pub name: String,
    /// A cell of the row (its policy, variant, rate, filter).
    pub cell: &'a Cell,
    /// Rows per object.
    pub by_object: BTreeMap<String, Vec<&'a Row<'a>>>,
}

impl ReportRow<'_> {
    /// Stats on one object.
    pub fn stats(&self, object: &str) -> Option<Stats> {
        self.by_object.get(object).map(|r| Stats::of(r.iter().copied()))
    }

    /// Stats over all objects, or over the paper's novel ones (Key, Cyl-S, Cyl-L, Prism).
    pub fn pooled(&self, novel_only: bool) -> Stats {
        Stats::of(
            self.by_object
                .iter()
                .filter(|(o, _)| !novel_only || paper::is_novel(o))
                .flat_map(|(_, r)| r.iter().copied()),
        )
    }
}

/// Groups rows by report row, in the config's order.
pub fn report_rows<'a>(meta: &'a Meta, rows: &'a [Row<'a>]) -> Vec<ReportRow<'a>> {
    let mut out: Vec<ReportRow<'a>> = Vec::new();
    for c in &meta.cells {
        let name = c.row();
        if !out.iter().any(|r| r.name == name) {
            out.push(ReportRow { name, cell: c, by_object: BTreeMap::new() });
        }
    }
    for r in rows {
        let name = r.cell.row();
        if let Some(rr) = out.iter_mut().find(|x| x.name == name) {
            rr.by_object.entry(r.cell.object.clone()).or_default().push(r);
        }
    }
    out
}

/// The objects in column order.
pub fn objects(meta: &Meta) -> Vec<String> {
    let mut v: Vec<String> = Vec::new();
    for c in &meta.cells {
        if !v.contains(&c.object) {
            v.push(c.object.clone());
        }
    }
    v
}

fn pct(x: f64) -> String {
    if x.is_finite() { format!("{:.1}", 100.0 * x) } else { "–".into() }
}

fn num(x: f64, digits: usize) -> String {
    if x.is_finite() { format!("{x:.digits$}") } else { "–".into() }
}

/// The paper's row of a report row: only the filtered rows compare (the paper's table is with
/// the DS filter; the expert has no filter).
fn paper_row<'a>(r: &'a ReportRow<'_>) -> Option<&'a str> {
    r.cell.paper.as_deref().filter(|_| r.cell.filter == "ds" || r.cell.filter == "-")
}

/// The whole report.
pub fn report_text(
    meta: &Meta,
    records: &BTreeMap<crate::grid::Unit, TrialRecord>,
    plots: &[PathBuf],
) -> String {
    let rows = store::rows(meta, records);
    let rr = report_rows(meta, &rows);
    let objs = objects(meta);
    let expected = units_of(&meta.cells, meta.poses, meta.trials_per_pose).len();
    let mut s = String::new();
    let _ = writeln!(s, "# Experiment `{}`\n", meta.name);
    let _ = writeln!(
        s,
        "Config `{}`, hash `{}`. {} poses per cell (hole perturbation seeds {}..={}), {} trials per pose. \
         {} of {} trials stored{}.\n",
        meta.config_file,
        meta.config_hash,
        meta.poses,
        meta.evaluation_base,
        meta.evaluation_base + u64::from(meta.poses.saturating_sub(1)),
        meta.trials_per_pose,
        records.len(),
        expected,
        if records.len() < expected { " (partial: run the missing shards, or rerun to resume)" } else { "" }
    );
    let _ = writeln!(
        s,
        "Evaluation seeds start at {}: demonstrations and optimisation use seeds below. The trials of a pose \
         differ in the policy's sampling noise (trial 0 seeds the policy with the pose's seed, later trials with a \
         mix of both). Deterministic policies (no policy, or the `expert`, `replay` and `constant` backends) run each pose once \
         and count it for each of its trials.\n",
        crate::config::MIN_EVALUATION_SEED
    );

    // Success in the paper's layout.
    let _ = writeln!(s, "## Success rate [%]\n");
    let _ = writeln!(
        s,
        "Measured, with the paper's figure in brackets (the paper: 50 poses x 2 trials, DS filter).\n"
    );
    let mut head = String::from("| policy |");
    let mut rule = String::from("|---|");
    for o in &objs {
        let _ = write!(head, " {} |", paper::title(o));
        rule.push_str("---|");
    }
    head.push_str(" novel-object average |");
    rule.push_str("---|");
    let _ = writeln!(s, "{head}\n{rule}");
    for r in &rr {
        let mut line = format!("| {} |", r.name);
        let pr = paper_row(r);
        for o in &objs {
            let cell = r.stats(o).map_or_else(|| "–".to_string(), |st| pct(st.rate()));
            let p = pr.and_then(|p| paper::success(p, o)).map(|v| format!(" ({v:.0})")).unwrap_or_default();
            let _ = write!(line, " {cell}{p} |");
        }
        let novel = r.pooled(true);
        let p = pr.and_then(paper::novel_average).map(|v| format!(" ({v:.1})")).unwrap_or_default();
        let _ = writeln!(line, " {}{p} |", if novel.trials == 0 { "–".into() } else { pct(novel.rate()) });
        s.push_str(&line);
    }

    // Execution time.
    let _ = writeln!(s, "\n## Execution time of the successful trials [s]\n");
    let _ = writeln!(
        s,
        "| policy | object | successes / trials | mean | q1 | median | q3 |\n|---|---|---|---|---|---|---|"
    );
    for r in &rr {
        for o in &objs {
            if let Some(st) = r.stats(o) {
                let _ = writeln!(
                    s,
                    "| {} | {} | {} / {} | {} | {} | {} | {} |",
                    r.name,
                    paper::title(o),
                    st.successes,
                    st.trials,
                    num(st.mean_time_s(), 2),
                    num(st.time_quantile(0.25), 2),
                    num(st.time_quantile(0.5), 2),
                    num(st.time_quantile(0.75), 2)
                );
            }
        }
    }

    // Efficiency.
    let _ = writeln!(s, "\n## Efficiency (success rate / mean execution time) [1/s]\n");
    let _ = writeln!(s, "{}", head.replace(" novel-object average |", " all objects |"));
    let _ = writeln!(s, "{rule}");
    for r in &rr {
        let mut line = format!("| {} |", r.name);
        for o in &objs {
            let _ =
                write!(line, " {} |", r.stats(o).map_or_else(|| "–".into(), |st| num(st.efficiency(), 4)));
        }
        let _ = writeln!(line, " {} |", num(r.pooled(false).efficiency(), 4));
        s.push_str(&line);
    }

    // Filter ablation.
    let _ = writeln!(s, "\n## Filter ablation (DS filter against `hold`, the same trials)\n");
    let pairs = ablation_pairs(&rr);
    if pairs.is_empty() {
        let _ = writeln!(s, "No policy ran with both the `ds` and the `hold` filter.");
    } else {
        let _ =
            writeln!(s, "| policy | object | ds [%] | hold [%] | difference [pp] |\n|---|---|---|---|---|");
        let (mut ds_all, mut hold_all) = (Stats::default(), Stats::default());
        for (ds, hold) in &pairs {
            for o in &objs {
                if let (Some(a), Some(b)) = (ds.stats(o), hold.stats(o)) {
                    let _ = writeln!(
                        s,
                        "| {} | {} | {} | {} | {} |",
                        ds.name.trim_end_matches(" ds"),
                        paper::title(o),
                        pct(a.rate()),
                        pct(b.rate()),
                        num(100.0 * (a.rate() - b.rate()), 1)
                    );
                }
            }
            let (a, b) = (ds.pooled(false), hold.pooled(false));
            ds_all.trials += a.trials;
            ds_all.successes += a.successes;
            hold_all.trials += b.trials;
            hold_all.successes += b.successes;
        }
        let _ = writeln!(
            s,
            "\nOverall: {} % with the filter, {} % without: the filter adds {} percentage points (paper: removing \
             the filter lowered success by {} %).",
            pct(ds_all.rate()),
            pct(hold_all.rate()),
            num(100.0 * (ds_all.rate() - hold_all.rate()), 2),
            paper::FILTER_DROP_PP
        );
    }

    // Success against the inference rate.
    let _ = writeln!(s, "\n## Success against the inference rate\n");
    let series = rate_series(&rr);
    if series.is_empty() {
        let _ = writeln!(s, "No policy ran at more than one inference rate.");
    } else {
        let _ = writeln!(s, "| model | rate [Hz] | success [%] (all objects) | trials |\n|---|---|---|---|");
        for (name, pts) in &series {
            for (rate, st) in pts {
                let _ = writeln!(s, "| {name} | {rate} | {} | {} |", pct(st.rate()), st.trials);
            }
        }
    }

    // End reasons.
    let _ = writeln!(s, "\n## End reasons per cell\n");
    let _ = writeln!(s, "| policy | object | end reasons (trials) |\n|---|---|---|");
    for r in &rr {
        for o in &objs {
            let Some(rows) = r.by_object.get(o) else { continue };
            let mut counts: BTreeMap<String, usize> = BTreeMap::new();
            for row in rows {
                *counts.entry(row.record.reason_class()).or_default() += 1;
            }
            let mut v: Vec<(String, usize)> = counts.into_iter().collect();
            v.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
            let text: Vec<String> = v.iter().map(|(k, n)| format!("{k}: {n}")).collect();
            let _ = writeln!(s, "| {} | {} | {} |", r.name, paper::title(o), text.join("; "));
        }
    }

    if !plots.is_empty() {
        let _ = writeln!(s, "\n## Plots\n");
        for p in plots {
            let name = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            let _ = writeln!(s, "![{name}]({name})\n");
        }
    }
    s
}

/// Pairs of report rows that differ only in the filter, `ds` then `hold`.
pub fn ablation_pairs<'a, 'b>(rr: &'b [ReportRow<'a>]) -> Vec<(&'b ReportRow<'a>, &'b ReportRow<'a>)> {
    let mut out = Vec::new();
    for a in rr.iter().filter(|r| r.cell.filter == "ds") {
        if let Some(b) = rr.iter().find(|b| {
            b.cell.filter == "hold"
                && b.cell.policy == a.cell.policy
                && b.cell.variant == a.cell.variant
                && b.cell.rate_hz == a.cell.rate_hz
        }) {
            out.push((a, b));
        }
    }
    out
}

/// Per (policy, variant, filter) run at several rates: (rate, pooled stats), by rate.
pub fn rate_series(rr: &[ReportRow<'_>]) -> Vec<(String, Vec<(f64, Stats)>)> {
    let mut out: Vec<(String, Vec<(f64, Stats)>)> = Vec::new();
    for r in rr {
        let Some(rate) = r.cell.rate_hz else { continue };
        let mut key = r.cell.policy.clone();
        if r.cell.variant != "-" {
            key = format!("{key} {}", r.cell.variant);
        }
        key = format!("{key} {}", r.cell.filter);
        match out.iter_mut().find(|(k, _)| *k == key) {
            Some((_, pts)) => pts.push((rate, r.pooled(false))),
            None => out.push((key, vec![(rate, r.pooled(false))])),
        }
    }
    out.retain(|(_, p)| p.len() > 1);
    for (_, p) in &mut out {
        p.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    out
}
