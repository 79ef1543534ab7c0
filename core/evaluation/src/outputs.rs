//! A grid's written outputs: the per-trial rows as `results.csv`, the plots, and the report that
//! names them.

use crate::error::EvalError;
use crate::report::report_text;
use crate::store::{self, Meta};
use std::path::Path;

/// Writes `results.csv`, the plots and `report.md` of the trials stored in `dir`.
pub fn write_outputs(dir: &Path, meta: &Meta) -> Result<(), EvalError> {
    let records = store::load_trials(dir, &meta.config_hash)?.records;
    let rows = store::rows(meta, &records);
    let csv_path = dir.join("results.csv");
    let csv = store::csv_text(&rows).map_err(|source| EvalError::Io { path: csv_path.clone(), source })?;
    store::write_atomic(&csv_path, csv.as_bytes())?;
    let plots = crate::plots::draw_all(dir, meta, &rows)?;
    store::write_atomic(&dir.join("report.md"), report_text(meta, &records, &plots).as_bytes())
}
