//! [`LeRobotWriter`]: episodes in, a LeRobot v3.0 dataset out, safe against a crash at any point.
//!
//! Every file appears under its final name only when complete (written as `NAME.tmp`, synced,
//! renamed). A finished episode is first written to `.staging/episode-NNNNNN.parquet` and then
//! appended as one row group to the open data file; the open data file becomes
//! `data/chunk-CCC/file-FFF.parquet` when it reaches the size limit or at [`LeRobotWriter::finish`],
//! and only then are its episodes' staging files removed. Each data file's footer lists its
//! episodes (key `tacdiff.episodes`), so reopening a folder finds the completed episodes from the
//! data files and the staging files alone and goes on from the next one.

use crate::error::{Result, arrow, invalid, io, json, pq};
use crate::schema::{
    self, ACTION_LEN, CHUNKS_SIZE, CODEBASE_VERSION, DATA_PATH, STATS_FEATURES, col, ep_col,
};
use crate::stats::FeatureStats;
use arrow_array::builder::{ListBuilder, StringBuilder};
use arrow_array::{
    ArrayRef, BooleanArray, FixedSizeListArray, Float32Array, Float64Array, Int64Array, RecordBatch,
    StringArray, UInt64Array,
};
use arrow_schema::{DataType, Field, Schema, SchemaRef};
use parquet::arrow::ArrowWriter;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::basic::Compression;
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use serde::{Deserialize, Serialize};
use serde_json::json;
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use tacdiff_core::executor::Trace;
use tacdiff_core::observation::OBSERVATION_LEN;
use tacdiff_core::observation::POSE_LEN;

/// Footer key: the dataset's identity ([`DatasetIdentity`] as JSON), in every file written.
pub const KV_DATASET: &str = "tacdiff.dataset";
/// Footer key of a data file: its episodes ([`EpisodeRecord`]s as a JSON list).
pub const KV_EPISODES: &str = "tacdiff.episodes";
/// Footer key of a staging file: its episode ([`EpisodeRecord`] as JSON).
pub const KV_EPISODE: &str = "tacdiff.episode";
/// Folder of the finished episodes not yet in a closed data file.
pub const STAGING_DIR: &str = ".staging";

const MIB: f64 = 1024.0 * 1024.0;

/// What the `action.equivalent` column is expressed against: the policy primitive of the
/// policy tree the dataset is collected for, with the impedance its command sets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EquivalentSpec {
    /// The policy tree file, as given to `collect --equivalent-for`.
    pub policy_tree: String,
    /// The primitive (its name; `policy_insert`).
    pub primitive: String,
    /// Its parameters as checked by the tree loader (JSON object).
    pub params: serde_json::Value,
    /// Diagonal of the stiffness K_p its command sets [N/m, Nm/rad].
    pub stiffness: [f64; 6],
    /// Diagonal of the damping its command sets [N s/m, Nm s/rad].
    pub damping: [f64; 6],
}

/// What a dataset is: reopening a folder with another identity is refused.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DatasetIdentity {
    /// The task string (`meta/tasks.parquet`).
    pub task: String,
    /// `robot_type` in `meta/info.json` (the driver plugin's name).
    pub robot_type: String,
    /// Frames per second.
    pub fps: u32,
    /// Episode k ran from seed `base_seed + k`.
    pub base_seed: u64,
    /// A hash of the task's settings (overrides applied): resuming with other settings is refused.
    pub fingerprint: String,
    /// The reference of the `action.equivalent` column; `None`: no such column. Absent in the
    /// footers of datasets written before it, which read as `None`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub equivalent: Option<EquivalentSpec>,
    /// The random wrench added to the executed command while recording (`collect --disturb`);
    /// `None`: none. The `action.equivalent` labels are the undisturbed command.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub disturbance: Option<tacdiff_core::executor::DisturbanceSpec>,
    /// The schema version of the data files ([`schema::SCHEMA_VERSION`]): a dataset of an older
    /// version (whose footers lack this field, read as 2) is not continued with newer columns.
    #[serde(default = "schema_version_before_it_was_stored")]
    pub schema_version: u64,
}

fn schema_version_before_it_was_stored() -> u64 {
    2
}

impl DatasetIdentity {
    /// What differs between a stored identity (`self`) and the one a run would write, in words.
    pub fn differences(&self, now: &DatasetIdentity) -> String {
        let mut d = Vec::new();
        if self.task != now.task {
            d.push(format!("task `{}`, now `{}`", self.task, now.task));
        }
        if self.robot_type != now.robot_type {
            d.push(format!("driver `{}`, now `{}`", self.robot_type, now.robot_type));
        }
        if self.fps != now.fps {
            d.push(format!("{} frames/s, now {}", self.fps, now.fps));
        }
        if self.base_seed != now.base_seed {
            d.push(format!("base seed {}, now {}", self.base_seed, now.base_seed));
        }
        if self.fingerprint != now.fingerprint {
            d.push(format!(
                "settings {}, now {} (the task with its --set overrides, or the tree file, changed)",
                self.fingerprint, now.fingerprint
            ));
        }
        if self.schema_version != now.schema_version {
            d.push(format!("schema version {}, now {}", self.schema_version, now.schema_version));
        }
        if self.equivalent != now.equivalent {
            let words = |e: &Option<EquivalentSpec>| {
                e.as_ref().map_or("no equivalent action".to_string(), |e| {
                    format!("equivalent action for {} (K {:?})", e.policy_tree, e.stiffness)
                })
            };
            d.push(format!("{}, now {}", words(&self.equivalent), words(&now.equivalent)));
        }
        if self.disturbance != now.disturbance {
            let words = |d: &Option<tacdiff_core::executor::DisturbanceSpec>| {
                d.as_ref().map_or("no disturbance".to_string(), |d| {
                    format!("disturbance {:?} every {} s", d.amplitude, d.period_s)
                })
            };
            d.push(format!("{}, now {}", words(&self.disturbance), words(&now.disturbance)));
        }
        d.join("; ")
    }
}

/// What to do about a folder that holds a dataset of other settings.
pub const MISMATCH_ADVICE: &str = "rerun with the same task and --set values to continue it, pass --restart to delete it and start \
     over, or give another --out";

/// Removes the dataset in `dir` (its `meta`, `data` and staging folders, nothing else), for
/// `collect --restart`; returns the number of files removed. A folder without a dataset is left
/// as it is.
pub fn remove_dataset(dir: &Path) -> Result<u64> {
    let mut removed = 0;
    for k in ["meta", "data", STAGING_DIR] {
        let p = dir.join(k);
        if p.is_dir() {
            removed += count_files(&p);
            std::fs::remove_dir_all(&p).map_err(io(&p))?;
        }
    }
    Ok(removed)
}

fn count_files(dir: &Path) -> u64 {
    std::fs::read_dir(dir)
        .map(|rd| rd.flatten().map(|e| if e.path().is_dir() { count_files(&e.path()) } else { 1 }).sum())
        .unwrap_or(0)
}

/// How to write a dataset.
#[derive(Clone, Debug)]
pub struct DatasetMeta {
    /// What the dataset is.
    pub identity: DatasetIdentity,
    /// Close a data file and start the next one past this size [MiB].
    pub data_file_size_mb: f64,
}

/// One episode as stored: where it lies and how it went.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRecord {
    /// Episode number (0, 1, ...).
    pub episode_index: u64,
    /// Seed the trial ran from.
    pub seed: u64,
    /// Whether the trial succeeded.
    pub success: bool,
    /// Why the trial ended.
    pub reason: String,
    /// Frames (control ticks).
    pub length: u64,
    /// Trial time [s].
    pub duration_s: f64,
    /// Chunk of the data file.
    pub chunk_index: u64,
    /// Data file inside the chunk.
    pub file_index: u64,
    /// `index` of the first frame.
    pub from_index: u64,
    /// One past the `index` of the last frame.
    pub to_index: u64,
    /// Statistics of the numeric features over this episode.
    pub stats: BTreeMap<String, FeatureStats>,
}

/// One finished trial to store.
#[derive(Clone, Copy, Debug)]
pub struct EpisodeInput<'a> {
    /// The trial's per-tick trace (with its leaf labels).
    pub trace: &'a Trace,
    /// Seed the trial ran from.
    pub seed: u64,
    /// Whether it succeeded (failed episodes are kept, marked false).
    pub success: bool,
    /// Why it ended, in words.
    pub reason: &'a str,
    /// Trial time [s].
    pub duration_s: f64,
}

/// What reopening a folder found.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ResumeInfo {
    /// Episodes found in closed data files.
    pub from_data_files: u64,
    /// Episodes recovered from staging files.
    pub from_staging: u64,
    /// Leftovers removed: partial `.tmp` files and staging files out of sequence or unreadable.
    pub removed: Vec<PathBuf>,
}

/// Totals of a finished dataset.
#[derive(Clone, Debug, PartialEq)]
pub struct DatasetTotals {
    /// Episodes.
    pub episodes: u64,
    /// Frames.
    pub frames: u64,
    /// Successful episodes.
    pub successes: u64,
    /// Size of the dataset folder [bytes].
    pub bytes: u64,
}

struct OpenFile {
    file_no: u64,
    tmp_path: PathBuf,
    final_path: PathBuf,
    writer: ArrowWriter<File>,
    records: Vec<EpisodeRecord>,
}

/// Writes a LeRobot v3.0 dataset, one episode at a time, in episode order.
pub struct LeRobotWriter {
    dir: PathBuf,
    meta: DatasetMeta,
    schema: SchemaRef,
    done: Vec<EpisodeRecord>,
    open: Option<OpenFile>,
    next_file_no: u64,
    resume: ResumeInfo,
}

/// Path of data file number `file_no` (chunks of [`CHUNKS_SIZE`] files).
pub fn data_file_path(dir: &Path, chunk_index: u64, file_index: u64) -> PathBuf {
    dir.join(format!("data/chunk-{chunk_index:03}/file-{file_index:03}.parquet"))
}

fn data_file_no_path(dir: &Path, file_no: u64) -> PathBuf {
    data_file_path(dir, file_no / CHUNKS_SIZE, file_no % CHUNKS_SIZE)
}

fn staging_path(dir: &Path, episode: u64) -> PathBuf {
    dir.join(STAGING_DIR).join(format!("episode-{episode:06}.parquet"))
}

fn tmp_of(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(".tmp");
    PathBuf::from(s)
}

fn props(kv: Vec<KeyValue>) -> WriterProperties {
    WriterProperties::builder()
        .set_compression(Compression::SNAPPY)
        .set_max_row_group_row_count(None)
        .set_max_row_group_bytes(None)
        .set_created_by(format!("tacdiff-recorder {}", env!("CARGO_PKG_VERSION")))
        .set_key_value_metadata(Some(kv))
        .build()
}

fn sync_and_rename(tmp: &Path, path: &Path) -> Result<()> {
    File::open(tmp).and_then(|f| f.sync_all()).map_err(io(tmp))?;
    std::fs::rename(tmp, path).map_err(io(path))
}

/// Writes a Parquet file atomically: one row group per batch.
pub(crate) fn write_parquet_atomic(
    path: &Path,
    schema: SchemaRef,
    batches: &[RecordBatch],
    kv: Vec<KeyValue>,
) -> Result<()> {
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).map_err(io(parent))?;
    }
    let tmp = tmp_of(path);
    let file = File::create(&tmp).map_err(io(&tmp))?;
    let mut w = ArrowWriter::try_new(file, schema, Some(props(kv))).map_err(pq(&tmp))?;
    for b in batches {
        w.write(b).map_err(pq(&tmp))?;
        w.flush().map_err(pq(&tmp))?;
    }
    w.close().map_err(pq(&tmp))?;
    sync_and_rename(&tmp, path)
}

fn write_json_atomic(path: &Path, value: &serde_json::Value) -> Result<()> {
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).map_err(io(parent))?;
    }
    let tmp = tmp_of(path);
    let mut text = serde_json::to_string_pretty(value).map_err(json(path))?;
    text.push('\n');
    std::fs::write(&tmp, text).map_err(io(&tmp))?;
    sync_and_rename(&tmp, path)
}

/// The footer's key-value metadata and row-group count of a Parquet file.
pub(crate) fn footer(path: &Path) -> Result<(HashMap<String, String>, usize)> {
    let file = File::open(path).map_err(io(path))?;
    let b = ParquetRecordBatchReaderBuilder::try_new(file).map_err(pq(path))?;
    let md = b.metadata();
    let kv = md
        .file_metadata()
        .key_value_metadata()
        .map(|kvs| kvs.iter().filter_map(|k| Some((k.key.clone(), k.value.clone()?))).collect())
        .unwrap_or_default();
    Ok((kv, md.num_row_groups()))
}

/// Opens a Parquet file for reading, refusing a footer with a negative column chunk offset or
/// size: parquet 60 asserts on those (`ColumnChunkMetaData::byte_range`) while reading.
pub(crate) fn open_reader(path: &Path) -> Result<ParquetRecordBatchReaderBuilder<File>> {
    let file = File::open(path).map_err(io(path))?;
    let b = ParquetRecordBatchReaderBuilder::try_new(file).map_err(pq(path))?;
    for c in b.metadata().row_groups().iter().flat_map(|rg| rg.columns()) {
        if c.dictionary_page_offset().unwrap_or(c.data_page_offset()) < 0 || c.compressed_size() < 0 {
            return Err(invalid(path, "corrupt Parquet footer: negative column chunk offset or size"));
        }
    }
    Ok(b)
}

/// Decodes every batch of `reader`. The parquet crate panics on some corrupt data pages (an
/// `expect` on a page encoding it has no decoder for, found by the dataset fuzzer): the panic is
/// contained here and the file reported as corrupt, so a damaged dataset is an error, not a crash.
pub(crate) fn decode_all(
    path: &Path,
    reader: parquet::arrow::arrow_reader::ParquetRecordBatchReader,
) -> Result<Vec<RecordBatch>> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        reader.map(|b| b.map_err(arrow(path))).collect::<Result<Vec<_>>>()
    }))
    .unwrap_or_else(|_| Err(invalid(path, "corrupt Parquet data: a page could not be decoded")))
}

/// The batches of one row group.
pub(crate) fn read_row_group(path: &Path, row_group: usize) -> Result<Vec<RecordBatch>> {
    let reader = open_reader(path)?
        .with_row_groups(vec![row_group])
        .with_batch_size(1 << 20)
        .build()
        .map_err(pq(path))?;
    decode_all(path, reader)
}

fn kv_json<T: for<'de> Deserialize<'de>>(kv: &HashMap<String, String>, key: &str, path: &Path) -> Result<T> {
    let text = kv
        .get(key)
        .ok_or_else(|| invalid(path, format!("no `{key}` footer entry: not written by tacdiff-recorder")))?;
    serde_json::from_str(text).map_err(json(path))
}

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

fn remove_tmp_files(dir: &Path, removed: &mut Vec<PathBuf>) -> Result<()> {
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(io(dir)(e)),
    };
    for entry in entries {
        let entry = entry.map_err(io(dir))?;
        let path = entry.path();
        let ft = entry.file_type().map_err(io(&path))?;
        if ft.is_dir() {
            remove_tmp_files(&path, removed)?;
        } else if path.extension().is_some_and(|e| e == "tmp") {
            std::fs::remove_file(&path).map_err(io(&path))?;
            removed.push(path);
        }
    }
    Ok(())
}

fn parse_numbered(name: &str, prefix: &str, suffix: &str) -> Option<u64> {
    name.strip_prefix(prefix)?.strip_suffix(suffix)?.parse().ok()
}

fn sorted_numbered(dir: &Path, prefix: &str, suffix: &str) -> Result<Vec<(u64, PathBuf)>> {
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(io(dir)(e)),
    };
    let mut out = Vec::new();
    for entry in entries {
        let entry = entry.map_err(io(dir))?;
        if let Some(n) = entry.file_name().to_str().and_then(|s| parse_numbered(s, prefix, suffix)) {
            out.push((n, entry.path()));
        }
    }
    out.sort();
    Ok(out)
}

/// Data files as (file number, path), in order.
fn list_data_files(dir: &Path) -> Result<Vec<(u64, PathBuf)>> {
    let mut out = Vec::new();
    for (chunk, chunk_dir) in sorted_numbered(&dir.join("data"), "chunk-", "")? {
        for (file, path) in sorted_numbered(&chunk_dir, "file-", ".parquet")? {
            out.push((chunk * CHUNKS_SIZE + file, path));
        }
    }
    Ok(out)
}

fn dir_size(path: &Path) -> u64 {
    let Ok(entries) = std::fs::read_dir(path) else { return 0 };
    entries
        .flatten()
        .map(|e| match e.file_type() {
            Ok(t) if t.is_dir() => dir_size(&e.path()),
            _ => e.metadata().map_or(0, |m| m.len()),
        })
        .sum()
}

/// Size of a folder and everything in it [bytes].
pub fn folder_size(path: &Path) -> u64 {
    dir_size(path)
}

impl LeRobotWriter {
    /// Opens `dir` for writing: creates it, or finds the episodes a previous run completed there
    /// (closed data files, then staging files) and continues after them. Partial files of a
    /// crashed run are removed. A folder that holds other things, a dataset of another identity
    /// or files this crate did not write is refused.
    pub fn open(dir: &Path, meta: DatasetMeta) -> Result<Self> {
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let mut resume = ResumeInfo::default();
        let known = ["meta", "data", STAGING_DIR];
        let mut other = Vec::new();
        for entry in std::fs::read_dir(dir).map_err(io(dir))? {
            let entry = entry.map_err(io(dir))?;
            let name = entry.file_name().to_string_lossy().into_owned();
            if !known.contains(&name.as_str()) {
                other.push(name);
            }
        }
        let has_dataset = known.iter().any(|k| dir.join(k).exists());
        if !has_dataset && !other.is_empty() {
            return Err(invalid(
                dir,
                format!(
                    "not a dataset folder and not empty (it holds {}); give a new or empty folder",
                    other.join(", ")
                ),
            ));
        }
        for k in known {
            remove_tmp_files(&dir.join(k), &mut resume.removed)?;
        }
        let identity = &meta.identity;
        let mut done: Vec<EpisodeRecord> = Vec::new();
        let files = list_data_files(dir)?;
        for (i, (no, path)) in files.iter().enumerate() {
            if *no != i as u64 {
                return Err(invalid(path, format!("data file number {no} where {i} was expected")));
            }
            let (kv, row_groups) = footer(path)?;
            let found: DatasetIdentity = kv_json(&kv, KV_DATASET, path)?;
            if &found != identity {
                return Err(crate::RecorderError::Mismatch {
                    path: dir.to_path_buf(),
                    message: format!(
                        "holds {} episodes of another task or other settings ({}); {MISMATCH_ADVICE}",
                        kv_json::<Vec<EpisodeRecord>>(&kv, KV_EPISODES, path).map_or(0, |r| r.len()),
                        found.differences(identity),
                    ),
                });
            }
            let recs: Vec<EpisodeRecord> = kv_json(&kv, KV_EPISODES, path)?;
            if recs.len() != row_groups {
                return Err(invalid(
                    path,
                    format!("{} row groups but {} episodes in its footer", row_groups, recs.len()),
                ));
            }
            for r in recs {
                let expected = done.len() as u64;
                let frames = done.last().map_or(0, |d| d.to_index);
                if r.episode_index != expected || r.from_index != frames {
                    return Err(invalid(
                        path,
                        format!(
                            "episode {} (frames from {}) where episode {expected} (frames from {frames}) \
                             was expected",
                            r.episode_index, r.from_index
                        ),
                    ));
                }
                done.push(r);
            }
        }
        resume.from_data_files = done.len() as u64;
        let schema = schema::data_schema(meta.identity.equivalent.is_some());
        let mut w = Self {
            dir: dir.to_path_buf(),
            meta,
            schema,
            done,
            open: None,
            next_file_no: files.len() as u64,
            resume,
        };
        if let Some((no, path)) = files.last() {
            let size = std::fs::metadata(path).map_err(io(path))?.len();
            if (size as f64) < w.limit_bytes() {
                w.reopen(*no, path)?;
            }
        }
        w.recover_staging()?;
        Ok(w)
    }

    fn limit_bytes(&self) -> f64 {
        self.meta.data_file_size_mb.max(0.0) * MIB
    }

    /// The dataset folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// What opening the folder found.
    pub fn resume_info(&self) -> &ResumeInfo {
        &self.resume
    }

    /// The number of the next episode to append (= the episodes stored so far).
    pub fn next_episode(&self) -> u64 {
        (self.done.len() + self.open.as_ref().map_or(0, |o| o.records.len())) as u64
    }

    /// Every episode stored so far, in order.
    pub fn episodes(&self) -> impl Iterator<Item = &EpisodeRecord> {
        self.done.iter().chain(self.open.iter().flat_map(|o| o.records.iter()))
    }

    fn total_frames(&self) -> u64 {
        self.episodes().last().map_or(0, |e| e.to_index)
    }

    fn ensure_open(&mut self, file_no: u64) -> Result<&mut OpenFile> {
        if self.open.is_none() {
            let final_path = data_file_no_path(&self.dir, file_no);
            if let Some(parent) = final_path.parent() {
                std::fs::create_dir_all(parent).map_err(io(parent))?;
            }
            let tmp_path = tmp_of(&final_path);
            let file = File::create(&tmp_path).map_err(io(&tmp_path))?;
            let kv = vec![KeyValue::new(KV_DATASET.to_string(), self.identity_json(&tmp_path)?)];
            let writer =
                ArrowWriter::try_new(file, self.schema.clone(), Some(props(kv))).map_err(pq(&tmp_path))?;
            self.open = Some(OpenFile { file_no, tmp_path, final_path, writer, records: Vec::new() });
            self.next_file_no = file_no + 1;
        }
        self.open.as_mut().ok_or_else(|| invalid(&self.dir, "no open data file"))
    }

    fn identity_json(&self, path: &Path) -> Result<String> {
        serde_json::to_string(&self.meta.identity).map_err(json(path))
    }

    /// Copies a closed, not yet full data file into a new open one (which replaces it on close).
    fn reopen(&mut self, file_no: u64, path: &Path) -> Result<()> {
        let (_, row_groups) = footer(path)?;
        let keep = self.done.len() - row_groups;
        let records = self.done.split_off(keep);
        self.ensure_open(file_no)?;
        for (rg, rec) in records.into_iter().enumerate() {
            let batches = read_row_group(path, rg)?;
            self.append_batches(rec, &batches)?;
        }
        Ok(())
    }

    fn recover_staging(&mut self) -> Result<()> {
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

    /// Appends one finished episode as the next episode: staged first (durable), then added to the
    /// open data file as one row group. Returns its record.
    pub fn append_episode(&mut self, input: &EpisodeInput<'_>) -> Result<EpisodeRecord> {
        let k = self.next_episode();
        let from = self.total_frames();
        let staging = staging_path(&self.dir, k);
        let (batch, stats) = episode_batch(&self.schema, input, k, from, &staging)?;
        let length = batch.num_rows() as u64;
        let file_no = self.open.as_ref().map_or(self.next_file_no, |o| o.file_no);
        let rec = EpisodeRecord {
            episode_index: k,
            seed: input.seed,
            success: input.success,
            reason: input.reason.to_string(),
            length,
            duration_s: input.duration_s,
            chunk_index: file_no / CHUNKS_SIZE,
            file_index: file_no % CHUNKS_SIZE,
            from_index: from,
            to_index: from + length,
            stats,
        };
        let kv = vec![
            KeyValue::new(KV_DATASET.to_string(), self.identity_json(&staging)?),
            KeyValue::new(KV_EPISODE.to_string(), serde_json::to_string(&rec).map_err(json(&staging))?),
        ];
        write_parquet_atomic(&staging, self.schema.clone(), std::slice::from_ref(&batch), kv)?;
        self.append_batches(rec.clone(), &[batch])?;
        Ok(rec)
    }

    fn append_batches(&mut self, mut rec: EpisodeRecord, batches: &[RecordBatch]) -> Result<()> {
        let file_no = self.open.as_ref().map_or(self.next_file_no, |o| o.file_no);
        let open = self.ensure_open(file_no)?;
        rec.chunk_index = open.file_no / CHUNKS_SIZE;
        rec.file_index = open.file_no % CHUNKS_SIZE;
        for b in batches {
            open.writer.write(b).map_err(pq(&open.tmp_path))?;
        }
        open.writer.flush().map_err(pq(&open.tmp_path))?;
        open.records.push(rec);
        let full = open.writer.bytes_written() as f64 >= self.limit_bytes();
        if full {
            self.close_open()?;
            self.write_meta()?;
        }
        Ok(())
    }

    /// Closes the open data file: footer with its episodes, sync, rename, staging files removed.
    fn close_open(&mut self) -> Result<()> {
        let Some(mut open) = self.open.take() else { return Ok(()) };
        if open.records.is_empty() {
            drop(open.writer);
            std::fs::remove_file(&open.tmp_path).map_err(io(&open.tmp_path))?;
            self.next_file_no = open.file_no;
            return Ok(());
        }
        let list = serde_json::to_string(&open.records).map_err(json(&open.tmp_path))?;
        open.writer.append_key_value_metadata(KeyValue::new(KV_EPISODES.to_string(), list));
        open.writer.close().map_err(pq(&open.tmp_path))?;
        sync_and_rename(&open.tmp_path, &open.final_path)?;
        for r in &open.records {
            let p = staging_path(&self.dir, r.episode_index);
            match std::fs::remove_file(&p) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => return Err(io(&p)(e)),
            }
        }
        self.next_file_no = open.file_no + 1;
        self.done.append(&mut open.records);
        Ok(())
    }

    /// Closes the open data file and writes the metadata; the dataset is complete.
    pub fn finish(mut self) -> Result<DatasetTotals> {
        self.close_open()?;
        self.write_meta()?;
        let staging = self.dir.join(STAGING_DIR);
        match std::fs::remove_dir_all(&staging) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(io(&staging)(e)),
        }
        Ok(DatasetTotals {
            episodes: self.done.len() as u64,
            frames: self.total_frames(),
            successes: self.done.iter().filter(|e| e.success).count() as u64,
            bytes: folder_size(&self.dir),
        })
    }

    /// Writes `meta/` for the episodes in closed data files.
    fn write_meta(&self) -> Result<()> {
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

/// `meta/tasks.parquet`: columns `task_index` and `task`, with the pandas metadata that makes
/// `task` the index (without it pandas reads the task string back as '0').
fn tasks_schema() -> SchemaRef {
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

fn episodes_batch(records: &[EpisodeRecord], task: &str, path: &Path) -> Result<RecordBatch> {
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
