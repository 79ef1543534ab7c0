//! The filter's effect on one trial (the paper's figure of raw policy output against the
//! filtered 1 kHz wrench): pose 0, trial 0 of the first cell that runs a policy through the
//! `ds` filter, rerun with its trace, the policy ticks kept in `filter_trial.csv`.

use crate::error::EvalError;
use crate::grid::Grid;
use crate::store::write_atomic;
use std::fmt::Write as _;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use tacdiff_core::executor::{Executor, TrialOutcome};
use tacdiff_core::plugin::Registry;
use tacdiff_core::runner::{TrialError, TrialJob, TrialSink, run_trials};

/// The file under the output folder.
pub const FILE: &str = "filter_trial.csv";

/// The primitive whose ticks the policy commands.
const POLICY_PRIMITIVE: &str = "policy_insert";

/// Columns: time, then raw (`df_`) and filtered (`ff_`) force and torque.
const HEADER: &str = "time_s,df_fx,df_fy,df_fz,df_tx,df_ty,df_tz,ff_fx,ff_fy,ff_fz,ff_tx,ff_ty,ff_tz";

struct Capture {
    csv: Mutex<Option<String>>,
    error: Mutex<Option<String>>,
}

impl TrialSink for Capture {
    fn finished(&self, _job: usize, _o: TrialOutcome, exec: &Executor) -> ControlFlow<()> {
        let trace = exec.trace();
        let mut s = format!("{HEADER}\n");
        for r in trace.rows.iter().filter(|r| trace.label(r) == POLICY_PRIMITIVE) {
            let _ = write!(s, "{:.3}", r.time_s);
            for v in r.policy_output.iter().chain(&r.feed_forward) {
                let _ = write!(s, ",{v:.5}");
            }
            s.push('\n');
        }
        *self.csv.lock().unwrap_or_else(|p| p.into_inner()) = Some(s);
        ControlFlow::Continue(())
    }

    fn failed(&self, e: TrialError) -> ControlFlow<()> {
        *self.error.lock().unwrap_or_else(|p| p.into_inner()) = Some(e.message);
        ControlFlow::Break(())
    }
}

/// The cell the figure is drawn from: the first with a policy and the `ds` filter.
pub fn cell_of(grid: &Grid) -> Option<usize> {
    grid.cells.iter().position(|c| c.filter == "ds")
}

/// Records the trial into `dir` unless it is there already; `None` when no cell filters a
/// policy.
pub fn record(
    grid: &Grid,
    dir: &Path,
    registry_factory: &(dyn Fn() -> Registry + Sync),
) -> Result<Option<PathBuf>, EvalError> {
    let Some(cell) = cell_of(grid) else { return Ok(None) };
    let path = dir.join(FILE);
    if path.is_file() {
        return Ok(Some(path));
    }
    let capture = Capture { csv: Mutex::new(None), error: Mutex::new(None) };
    let job = TrialJob::plain(0, grid.evaluation_base);
    let tasks = [&grid.tasks[cell]];
    run_trials(&tasks, registry_factory, &[job], 1, true, &capture)?;
    if let Some(m) = capture.error.into_inner().unwrap_or_else(|p| p.into_inner()) {
        return Err(EvalError::Corrupt { path, message: format!("the traced trial could not run: {m}") });
    }
    match capture.csv.into_inner().unwrap_or_else(|p| p.into_inner()) {
        Some(csv) => {
            write_atomic(&path, csv.as_bytes())?;
            Ok(Some(path))
        }
        None => Ok(None),
    }
}

/// One policy tick: time [s], the raw policy output F_df and the filtered F_ff [N, Nm].
pub type Tick = (f64, [f64; 6], [f64; 6]);

/// Reads `filter_trial.csv`, one [`Tick`] per policy tick.
pub fn read(dir: &Path) -> Option<Vec<Tick>> {
    let text = std::fs::read_to_string(dir.join(FILE)).ok()?;
    let mut out = Vec::new();
    for line in text.lines().skip(1) {
        let v: Vec<f64> = line.split(',').filter_map(|x| x.parse().ok()).collect();
        if v.len() != 13 {
            return None;
        }
        let raw = std::array::from_fn(|i| v[1 + i]);
        let filtered = std::array::from_fn(|i| v[7 + i]);
        out.push((v[0], raw, filtered));
    }
    (!out.is_empty()).then_some(out)
}
