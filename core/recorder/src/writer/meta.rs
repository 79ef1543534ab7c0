//! `meta/`: info.json, stats.json, the tasks and episodes tables, rewritten after each closed
//! data file.

use super::LeRobotWriter;
use super::batch::{episodes_batch, tasks_schema};
use super::records::KV_DATASET;
use crate::error::{Result, arrow, json};
use crate::parquet_io::{write_json_atomic, write_parquet_atomic};
use crate::schema::{self, ACTION_LEN, CHUNKS_SIZE, CODEBASE_VERSION, DATA_PATH, STATS_FEATURES, col};
use crate::stats::FeatureStats;
use arrow_array::{Int64Array, RecordBatch, StringArray};
use parquet::file::metadata::KeyValue;
use serde_json::json;
use std::sync::Arc;

impl LeRobotWriter {
    /// Writes `meta/` for the episodes in closed data files.
    pub(super) fn write_meta(&self) -> Result<()> {
        let meta_dir = self.dir.join("meta");
        let n = self.done.len() as u64;
        let frames = self.done.last().map_or(0, |e| e.to_index);
        let size = self.meta.data_file_size_mb;
        let size_json =
            if size.fract() == 0.0 && size.abs() < 1e15 { json!(size as i64) } else { json!(size) };
        let info = json!({
            "codebase_version": CODEBASE_VERSION,
            "robot_type": self.meta.identity.robot_type,
            "total_episodes": n,
            "total_frames": frames,
            "total_tasks": 1,
            "chunks_size": CHUNKS_SIZE,
            "data_files_size_in_mb": size_json,
            "video_files_size_in_mb": 500,
            "fps": self.meta.identity.fps,
            "splits": {"train": format!("0:{n}")},
            "data_path": DATA_PATH,
            "video_path": null,
            "features": schema::features_json(self.meta.identity.equivalent.is_some()),
            (schema::SCHEMA_VERSION_KEY): schema::SCHEMA_VERSION,
        });
        let mut info = info;
        if let (Some(eq), Some(m)) = (&self.meta.identity.equivalent, info.as_object_mut()) {
            m.insert(schema::EQUIVALENT_KEY.to_string(), serde_json::to_value(eq).map_err(json(&meta_dir))?);
        }
        if let (Some(d), Some(m)) = (&self.meta.identity.disturbance, info.as_object_mut()) {
            m.insert(schema::DISTURBANCE_KEY.to_string(), serde_json::to_value(d).map_err(json(&meta_dir))?);
        }
        // Statistics over all stored episodes.
        let mut stats = serde_json::Map::new();
        let eq_stats = self.meta.identity.equivalent.as_ref().map(|_| (col::ACTION_EQUIVALENT, ACTION_LEN));
        for (name, width) in STATS_FEATURES.into_iter().chain(eq_stats) {
            let mut s = FeatureStats::new(width);
            for e in &self.done {
                if let Some(x) = e.stats.get(name) {
                    s.merge(x);
                }
            }
            stats.insert(name.to_string(), s.to_json());
        }
        write_parquet_atomic(
            &meta_dir.join("tasks.parquet"),
            tasks_schema(),
            &[self.tasks_batch()?],
            vec![],
        )?;
        let ep_path = meta_dir.join("episodes/chunk-000/file-000.parquet");
        let ep_batch = episodes_batch(&self.done, &self.meta.identity.task, &ep_path)?;
        let kv = vec![KeyValue::new(KV_DATASET.to_string(), self.identity_json(&ep_path)?)];
        write_parquet_atomic(&ep_path, schema::episodes_schema(), &[ep_batch], kv)?;
        write_json_atomic(&meta_dir.join("stats.json"), &serde_json::Value::Object(stats))?;
        write_json_atomic(&meta_dir.join("info.json"), &info)
    }

    fn tasks_batch(&self) -> Result<RecordBatch> {
        let path = self.dir.join("meta/tasks.parquet");
        RecordBatch::try_new(
            tasks_schema(),
            vec![
                Arc::new(Int64Array::from(vec![0i64])),
                Arc::new(StringArray::from(vec![self.meta.identity.task.as_str()])),
            ],
        )
        .map_err(arrow(&path))
    }
}
