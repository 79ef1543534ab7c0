//! [`LeRobotWriter`]: episodes in, a LeRobot v3.0 dataset out, safe against a crash at any point.
//!
//! Every file appears under its final name only when complete (written as `NAME.tmp`, synced,
//! renamed). A finished episode is first written to `.staging/episode-NNNNNN.parquet` and then
//! appended as one row group to the open data file; the open data file becomes
//! `data/chunk-CCC/file-FFF.parquet` when it reaches the size limit or at [`LeRobotWriter::finish`],
//! and only then are its episodes' staging files removed. Each data file's footer lists its
//! episodes (key `tacdiff.episodes`), so reopening a folder finds the completed episodes from the
//! data files and the staging files alone and goes on from the next one.

mod batch;
mod identity;
mod layout;
mod meta;
mod records;
mod staging;

pub(crate) use batch::{EPISODE_COLUMNS, episode_batch};
pub use identity::{DatasetIdentity, DatasetMeta, EquivalentSpec, MISMATCH_ADVICE};
pub use layout::{STAGING_DIR, data_file_path, folder_size, remove_dataset};
pub use records::{
    DatasetTotals, EpisodeInput, EpisodeRecord, KV_DATASET, KV_EPISODE, KV_EPISODES, ResumeInfo,
};

use self::layout::{data_file_no_path, list_data_files, remove_tmp_files, staging_path};
use crate::error::{Result, invalid, io, json, pq};
use crate::parquet_io::{
    footer, kv_json, props, read_row_group, sync_and_rename, tmp_of, write_parquet_atomic,
};
use crate::schema::{self, CHUNKS_SIZE};
use arrow_array::RecordBatch;
use arrow_schema::SchemaRef;
use parquet::arrow::ArrowWriter;
use parquet::file::metadata::KeyValue;
use std::fs::File;
use std::path::{Path, PathBuf};

const MIB: f64 = 1024.0 * 1024.0;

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
}
