//! The output folder: `experiment.json` (the config hash and the grid), one small JSON file per
//! finished trial under `trials/` (written to a temporary name, synced, renamed into place, so a
//! kill at any moment leaves either the whole file or none), and `results.csv` built from them.
//!
//! A trial's file name is its unit (cell, pose, trial), so a rerun skips it and no trial can be
//! stored twice.

use crate::error::EvalError;
use crate::grid::{Cell, Unit};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Version of the files written here.
pub const FORMAT: u32 = 1;

/// `experiment.json`: what the folder's trials belong to.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
pub struct Meta {
    /// [`FORMAT`].
    pub format: u32,
    /// The config's name.
    pub name: String,
    /// The config file, as given.
    pub config_file: String,
    /// Hash of the config and its task and tree files.
    pub config_hash: String,
    /// Seed of pose 0.
    pub evaluation_base: u64,
    /// Poses per cell.
    pub poses: u32,
    /// Trials per pose.
    pub trials_per_pose: u32,
    /// The cells.
    pub cells: Vec<Cell>,
}

/// One finished trial as stored.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
pub struct TrialRecord {
    /// Cell index.
    pub cell: usize,
    /// Pose index.
    pub pose: u32,
    /// Trial of the pose.
    pub trial: u32,
    /// The world's seed.
    pub seed: u64,
    /// The policy's seed.
    pub policy_seed: u64,
    /// Whether it succeeded.
    pub success: bool,
    /// Trial time [s].
    pub time_s: f64,
    /// Final depth [m].
    pub depth_m: f64,
    /// The reason with what was running ([`tacdiff_core::executor::TrialOutcome::end_text`]).
    pub end_reason: String,
    /// The reason's kind (`time_limit`, `safety_stop`).
    pub end_kind: String,
    /// The leaf that was running at the end.
    pub end_node: Option<String>,
    /// Its phase.
    pub end_phase: Option<String>,
    /// The config hash it was run under.
    pub config_hash: String,
}

impl TrialRecord {
    /// The record's unit.
    pub fn unit(&self) -> Unit {
        Unit { cell: self.cell, pose: self.pose, trial: self.trial }
    }

    /// `time limit in corner_insert (phase wiggle)`: the reason without its numbers, to count.
    pub fn reason_class(&self) -> String {
        let mut s = self.end_kind.replace('_', " ");
        match (&self.end_node, &self.end_phase) {
            (Some(n), Some(p)) => s.push_str(&format!(" in {n} (phase {p})")),
            (Some(n), None) => s.push_str(&format!(" in {n}")),
            _ => {}
        }
        s
    }
}

/// The file of `unit` under `trials/`.
pub fn trial_file(dir: &Path, u: &Unit) -> PathBuf {
    dir.join("trials").join(format!("c{:04}-p{:06}-t{:03}.json", u.cell, u.pose, u.trial))
}

/// Writes `bytes` to `path` so that a crash leaves the old file or the new one, never part:
/// a temporary file in the same folder, synced, renamed over `path`, the folder synced.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), EvalError> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = dir.join(format!(".tmp-{}-{name}", std::process::id()));
    let mut f = std::fs::File::create(&tmp).map_err(EvalError::io(&tmp))?;
    f.write_all(bytes).and_then(|()| f.sync_all()).map_err(EvalError::io(&tmp))?;
    drop(f);
    std::fs::rename(&tmp, path).map_err(EvalError::io(path))?;
    // The rename is durable once the folder is synced (best effort: not every file system can).
    if let Ok(d) = std::fs::File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

/// Stores one finished trial.
pub fn store_trial(dir: &Path, r: &TrialRecord) -> Result<(), EvalError> {
    let path = trial_file(dir, &r.unit());
    let bytes = serde_json::to_vec(r)
        .map_err(|e| EvalError::Corrupt { path: path.clone(), message: e.to_string() })?;
    write_atomic(&path, &bytes)
}

/// Reads `experiment.json` of `dir`, if there is one.
pub fn read_meta(dir: &Path) -> Result<Option<Meta>, EvalError> {
    let path = dir.join("experiment.json");
    match std::fs::read(&path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(EvalError::Io { path, source: e }),
        Ok(b) => serde_json::from_slice(&b).map(Some).map_err(|e| EvalError::Corrupt {
            path,
            message: format!("not an experiment.json of this version: {e}"),
        }),
    }
}

/// Writes `experiment.json`.
pub fn write_meta(dir: &Path, m: &Meta) -> Result<(), EvalError> {
    let path = dir.join("experiment.json");
    let bytes = serde_json::to_vec_pretty(m)
        .map_err(|e| EvalError::Corrupt { path: path.clone(), message: e.to_string() })?;
    write_atomic(&path, &bytes)
}

/// What [`load_trials`] found.
#[derive(Debug, Default)]
pub struct Loaded {
    /// The stored trials by unit.
    pub records: BTreeMap<Unit, TrialRecord>,
    /// Files left by a killed writer (temporary names) or unreadable, removed.
    pub removed: Vec<PathBuf>,
}

/// Reads every stored trial of `dir` whose config hash is `hash`. Temporary files of a killed
/// run, and files that do not parse (a crash before the data reached the disk), are removed:
/// their trials run again.
pub fn load_trials(dir: &Path, hash: &str) -> Result<Loaded, EvalError> {
    let tdir = dir.join("trials");
    let mut out = Loaded::default();
    let entries = match std::fs::read_dir(&tdir) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(out),
        r => r.map_err(EvalError::io(&tdir))?,
    };
    for e in entries {
        let path = e.map_err(EvalError::io(&tdir))?.path();
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        if !name.ends_with(".json") || name.starts_with(".tmp-") {
            if name.starts_with(".tmp-") {
                std::fs::remove_file(&path).map_err(EvalError::io(&path))?;
                out.removed.push(path);
            }
            continue;
        }
        let parsed: Option<TrialRecord> =
            std::fs::read(&path).ok().and_then(|b| serde_json::from_slice(&b).ok());
        match parsed {
            Some(r) if trial_file(dir, &r.unit()) == path => {
                if r.config_hash != hash {
                    return Err(EvalError::Corrupt {
                        path,
                        message: format!("a trial of config {} in a folder of config {hash}", r.config_hash),
                    });
                }
                out.records.insert(r.unit(), r);
            }
            _ => {
                std::fs::remove_file(&path).map_err(EvalError::io(&path))?;
                out.removed.push(path);
            }
        }
    }
    Ok(out)
}

/// One row of `results.csv`: a trial of a cell. A deterministic cell's pose ran once; its
/// record stands for every trial of the pose (`counted_from_trial` 0).
#[derive(Clone, Debug, PartialEq)]
pub struct Row<'a> {
    /// The cell.
    pub cell: &'a Cell,
    /// The stored trial.
    pub record: &'a TrialRecord,
    /// The row's trial number.
    pub trial: u32,
}

/// The rows of `records` (deterministic cells' poses counted once per trial), in grid order.
pub fn rows<'a>(meta: &'a Meta, records: &'a BTreeMap<Unit, TrialRecord>) -> Vec<Row<'a>> {
    let mut out = Vec::new();
    for r in records.values() {
        let Some(cell) = meta.cells.get(r.cell) else { continue };
        if cell.deterministic {
            for trial in 0..meta.trials_per_pose {
                out.push(Row { cell, record: r, trial });
            }
        } else {
            out.push(Row { cell, record: r, trial: r.trial });
        }
    }
    out
}

/// Columns of `results.csv`.
pub const CSV_COLUMNS: [&str; 18] = [
    "policy",
    "variant",
    "rate_hz",
    "filter",
    "object",
    "seed",
    "trial",
    "success",
    "time_s",
    "depth_m",
    "end_reason",
    "config_hash",
    "paper_row",
    "pose",
    "policy_seed",
    "counted_from_trial",
    "end_kind",
    "end_node",
];

/// `results.csv` text of `rows` (RFC 4180 through the `csv` crate: a field is quoted when it
/// holds a comma, quote or line break, quotes doubled).
pub fn csv_text(rows: &[Row<'_>]) -> std::io::Result<String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(CSV_COLUMNS)?;
    for r in rows {
        let (c, t) = (r.cell, r.record);
        let counted = if c.deterministic && r.trial != t.trial { t.trial.to_string() } else { String::new() };
        let fields = [
            c.policy.clone(),
            c.variant.clone(),
            c.rate_hz.map(|x| x.to_string()).unwrap_or_default(),
            c.filter.clone(),
            c.object.clone(),
            t.seed.to_string(),
            r.trial.to_string(),
            t.success.to_string(),
            format!("{:.3}", t.time_s),
            format!("{:.6}", t.depth_m),
            t.end_reason.clone(),
            t.config_hash.clone(),
            c.paper.clone().unwrap_or_default(),
            t.pose.to_string(),
            t.policy_seed.to_string(),
            counted,
            t.end_kind.clone(),
            t.end_node.clone().unwrap_or_default(),
        ];
        w.write_record(&fields)?;
    }
    let bytes = w.into_inner().map_err(|e| e.into_error())?;
    String::from_utf8(bytes).map_err(std::io::Error::other)
}

#[cfg(test)]
mod tests {
    /// The fields of one record as `csv` writes them.
    fn line(fields: &[&str]) -> String {
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record(fields).expect("write");
        String::from_utf8(w.into_inner().expect("flush")).expect("utf-8")
    }

    #[test]
    fn fields_with_commas_quotes_and_line_breaks_are_quoted() {
        assert_eq!(line(&["plain", ""]), "plain,\n");
        assert_eq!(line(&["a, b", "x"]), "\"a, b\",x\n");
        assert_eq!(line(&["say \"x\"", "y"]), "\"say \"\"x\"\"\",y\n");
        assert_eq!(
            line(&["two\nlines", "cr\r", "#not a comment", " spaced "]),
            "\"two\nlines\",\"cr\r\",#not a comment, spaced \n"
        );
    }
}
