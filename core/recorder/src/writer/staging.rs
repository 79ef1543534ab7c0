//! Recovering the finished episodes an interrupted run left in `.staging/`.

use super::LeRobotWriter;
use super::identity::{DatasetIdentity, MISMATCH_ADVICE};
use super::layout::{STAGING_DIR, sorted_numbered};
use super::records::{EpisodeRecord, KV_DATASET, KV_EPISODE};
use crate::error::{Result, io};
use crate::parquet_io::{footer, kv_json, read_row_group};
use arrow_array::RecordBatch;
use std::path::Path;

impl LeRobotWriter {
    pub(super) fn recover_staging(&mut self) -> Result<()> {
        let staged = sorted_numbered(&self.dir.join(STAGING_DIR), "episode-", ".parquet")?;
        let staged_count = staged.len();
        let mut accepting = true;
        for (k, path) in staged {
            let next = self.next_episode();
            if k < next {
                // Already in a closed data file.
                std::fs::remove_file(&path).map_err(io(&path))?;
                continue;
            }
            // A staged episode of other settings is the previous run's data: never dropped
            // silently.
            if let Ok((kv, _)) = footer(&path)
                && let Ok(id) = kv_json::<DatasetIdentity>(&kv, KV_DATASET, &path)
                && id != self.meta.identity
            {
                return Err(crate::RecorderError::Mismatch {
                    path: self.dir.clone(),
                    message: format!(
                        "holds {} staged episodes of an interrupted run with other settings ({}); {MISMATCH_ADVICE}",
                        staged_count,
                        id.differences(&self.meta.identity),
                    ),
                });
            }
            let got =
                if accepting && k == next { self.read_staged(&path, next).ok().flatten() } else { None };
            match got {
                Some((rec, batches)) => {
                    self.append_batches(rec, &batches)?;
                    self.resume.from_staging += 1;
                }
                None => {
                    // Out of sequence or unreadable: the episode is recorded again.
                    accepting = false;
                    std::fs::remove_file(&path).map_err(io(&path))?;
                    self.resume.removed.push(path);
                }
            }
        }
        Ok(())
    }

    fn read_staged(&self, path: &Path, next: u64) -> Result<Option<(EpisodeRecord, Vec<RecordBatch>)>> {
        let (kv, row_groups) = footer(path)?;
        let id: DatasetIdentity = kv_json(&kv, KV_DATASET, path)?;
        let rec: EpisodeRecord = kv_json(&kv, KV_EPISODE, path)?;
        if id != self.meta.identity
            || rec.episode_index != next
            || rec.from_index != self.total_frames()
            || row_groups != 1
        {
            return Ok(None);
        }
        let batches = read_row_group(path, 0)?;
        let rows: usize = batches.iter().map(|b| b.num_rows()).sum();
        Ok((rows as u64 == rec.length).then_some((rec, batches)))
    }
}
