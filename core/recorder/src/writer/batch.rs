//! The Arrow batches written: one episode's data rows with its statistics, the tasks table and
//! the episodes table.

use super::records::{EpisodeInput, EpisodeRecord};
use crate::error::{Result, arrow, invalid};
use crate::schema::{self, ACTION_LEN, STATS_FEATURES, col, ep_col};
use crate::stats::FeatureStats;
use arrow_array::builder::{ListBuilder, StringBuilder};
use arrow_array::{
    ArrayRef, BooleanArray, FixedSizeListArray, Float32Array, Float64Array, Int64Array, RecordBatch,
    StringArray, UInt64Array,
};
use arrow_schema::{DataType, Field, Schema, SchemaRef};
use serde_json::json;
use std::collections::{BTreeMap, HashMap};
use std::path::Path;
use std::sync::Arc;
use tacdiff_core::observation::OBSERVATION_LEN;
use tacdiff_core::observation::POSE_LEN;

fn list_f32(values: Vec<f32>, n: usize) -> std::result::Result<FixedSizeListArray, arrow_schema::ArrowError> {
    FixedSizeListArray::try_new(
        Arc::new(Field::new("item", DataType::Float32, true)),
        n as i32,
        Arc::new(Float32Array::from(values)),
        None,
    )
}

/// Builds the data rows of one episode and its statistics.
pub(crate) fn episode_batch(
    schema: &SchemaRef,
    input: &EpisodeInput<'_>,
    episode_index: u64,
    from_index: u64,
    path: &Path,
) -> Result<(RecordBatch, BTreeMap<String, FeatureStats>)> {
    let rows = &input.trace.rows;
    let n = rows.len();
    let mut stats: BTreeMap<String, FeatureStats> =
        STATS_FEATURES.iter().map(|(name, w)| ((*name).to_string(), FeatureStats::new(*w))).collect();
    let with_eq = schema.column_with_name(col::ACTION_EQUIVALENT).is_some();
    if with_eq {
        stats.insert(col::ACTION_EQUIVALENT.to_string(), FeatureStats::new(ACTION_LEN));
    }
    let mut state = Vec::with_capacity(n * OBSERVATION_LEN);
    let mut pose = Vec::with_capacity(n * POSE_LEN);
    let mut pose64 = [0.0f64; POSE_LEN];
    let mut action = Vec::with_capacity(n * ACTION_LEN);
    let mut equivalent = Vec::with_capacity(if with_eq { n * ACTION_LEN } else { 0 });
    let mut eq64 = [0.0f64; ACTION_LEN];
    let mut ts = Vec::with_capacity(n);
    let mut frame = Vec::with_capacity(n);
    let mut index = Vec::with_capacity(n);
    let mut obs64 = [0.0f64; OBSERVATION_LEN];
    let mut act64 = [0.0f64; ACTION_LEN];
    for (i, r) in rows.iter().enumerate() {
        for (j, v) in r.observation.iter().enumerate() {
            let v = *v as f32;
            state.push(v);
            obs64[j] = f64::from(v);
        }
        for (j, v) in r.hole_pose.iter().enumerate() {
            let v = *v as f32;
            pose.push(v);
            pose64[j] = f64::from(v);
        }
        for (j, v) in r.feed_forward.iter().enumerate() {
            let v = *v as f32;
            action.push(v);
            act64[j] = f64::from(v);
        }
        if with_eq {
            let Some(a) = r.equivalent_action else {
                return Err(invalid(
                    path,
                    format!("frame {i} has no equivalent action: the executor ran without a reference"),
                ));
            };
            for (j, v) in a.iter().enumerate() {
                let v = *v as f32;
                if !v.is_finite() {
                    return Err(invalid(path, format!("frame {i}: equivalent action {j} is {v}")));
                }
                equivalent.push(v);
                eq64[j] = f64::from(v);
            }
        }
        let t = r.time_s as f32;
        ts.push(t);
        let (fi, gi) = (i as i64, (from_index + i as u64) as i64);
        frame.push(fi);
        index.push(gi);
        let mut put = |name: &str, x: &[f64]| {
            if let Some(s) = stats.get_mut(name) {
                s.push(x);
            }
        };
        put(col::STATE, &obs64);
        put(col::POSE, &pose64);
        put(col::ACTION, &act64);
        if with_eq {
            put(col::ACTION_EQUIVALENT, &eq64);
        }
        put(col::TIMESTAMP, &[f64::from(t)]);
        put(col::FRAME_INDEX, &[fi as f64]);
        put(col::EPISODE_INDEX, &[episode_index as f64]);
        put(col::INDEX, &[gi as f64]);
        put(col::TASK_INDEX, &[0.0]);
    }
    let ep = episode_index as i64;
    let mut columns: Vec<ArrayRef> = vec![
        Arc::new(list_f32(state, OBSERVATION_LEN).map_err(arrow(path))?),
        Arc::new(list_f32(pose, POSE_LEN).map_err(arrow(path))?),
        Arc::new(list_f32(action, ACTION_LEN).map_err(arrow(path))?),
    ];
    if with_eq {
        columns.push(Arc::new(list_f32(equivalent, ACTION_LEN).map_err(arrow(path))?));
    }
    columns.extend::<[ArrayRef; 8]>([
        Arc::new(Float32Array::from(ts)),
        Arc::new(Int64Array::from(frame)),
        Arc::new(Int64Array::from(vec![ep; n])),
        Arc::new(Int64Array::from(index)),
        Arc::new(Int64Array::from(vec![0i64; n])),
        Arc::new(BooleanArray::from(vec![input.success; n])),
        Arc::new(StringArray::from_iter_values(rows.iter().map(|r| input.trace.label(r)))),
        Arc::new(StringArray::from_iter_values(rows.iter().map(|r| input.trace.phase_label(r)))),
    ]);
    let batch = RecordBatch::try_new(schema.clone(), columns).map_err(arrow(path))?;
    Ok((batch, stats))
}

/// `meta/tasks.parquet`: columns `task_index` and `task`, with the pandas metadata that makes
/// `task` the index (without it pandas reads the task string back as '0').
pub(super) fn tasks_schema() -> SchemaRef {
    let pandas = json!({
        "index_columns": ["task"],
        "column_indexes": [{"name": null, "field_name": null, "pandas_type": "unicode", "numpy_type": "object", "metadata": {"encoding": "UTF-8"}}],
        "columns": [
            {"name": "task_index", "field_name": "task_index", "pandas_type": "int64", "numpy_type": "int64", "metadata": null},
            {"name": "task", "field_name": "task", "pandas_type": "unicode", "numpy_type": "object", "metadata": null}
        ],
        "creator": {"library": "tacdiff-recorder", "version": env!("CARGO_PKG_VERSION")},
        "pandas_version": "2.2.3"
    });
    let metadata: HashMap<String, String> = [("pandas".to_string(), pandas.to_string())].into();
    Arc::new(
        Schema::new(vec![
            Field::new("task_index", DataType::Int64, false),
            Field::new("task", DataType::Utf8, false),
        ])
        .with_metadata(metadata),
    )
}

pub(super) fn episodes_batch(records: &[EpisodeRecord], task: &str, path: &Path) -> Result<RecordBatch> {
    let i64s = |f: &dyn Fn(&EpisodeRecord) -> u64| -> ArrayRef {
        Arc::new(Int64Array::from(records.iter().map(|r| f(r) as i64).collect::<Vec<_>>()))
    };
    let mut tasks =
        ListBuilder::new(StringBuilder::new()).with_field(Arc::new(Field::new("item", DataType::Utf8, true)));
    for _ in records {
        tasks.values().append_value(task);
        tasks.append(true);
    }
    RecordBatch::try_new(
        schema::episodes_schema(),
        vec![
            i64s(&|r| r.episode_index),
            Arc::new(tasks.finish()),
            i64s(&|r| r.length),
            i64s(&|r| r.chunk_index),
            i64s(&|r| r.file_index),
            i64s(&|r| r.from_index),
            i64s(&|r| r.to_index),
            i64s(&|_| 0),
            i64s(&|_| 0),
            Arc::new(BooleanArray::from(records.iter().map(|r| r.success).collect::<Vec<_>>())),
            Arc::new(UInt64Array::from(records.iter().map(|r| r.seed).collect::<Vec<_>>())),
            Arc::new(StringArray::from_iter_values(records.iter().map(|r| r.reason.as_str()))),
            Arc::new(Float64Array::from(records.iter().map(|r| r.duration_s).collect::<Vec<_>>())),
        ],
    )
    .map_err(arrow(path))
}

/// Column names the episodes file must have (checked by readers).
pub(crate) const EPISODE_COLUMNS: [&str; 4] =
    [ep_col::EPISODE_INDEX, ep_col::LENGTH, ep_col::DATA_CHUNK, ep_col::DATA_FILE];
