//! Reading a dataset back: its summary (`tacdiff dataset info`) and one episode's frames.

use crate::error::{Result, invalid, io, json};
use crate::parquet_io::{footer, read_all, read_row_group};
use crate::schema::{ACTION_LEN, EQUIVALENT_KEY, SCHEMA_VERSION, SCHEMA_VERSION_KEY, col, ep_col};
use crate::writer::{EPISODE_COLUMNS, EquivalentSpec, STAGING_DIR, data_file_path, folder_size};
use arrow_array::cast::AsArray;
use arrow_array::types::{Float32Type, Float64Type, Int64Type, UInt64Type};
use arrow_array::{Array, RecordBatch};
use arrow_schema::DataType;
use std::path::{Path, PathBuf};
use tacdiff_core::observation::{OBSERVATION_LEN, POSE_LEN};

/// One episode as the episodes file lists it.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeSummary {
    /// Episode number.
    pub episode_index: u64,
    /// Frames.
    pub length: u64,
    /// Chunk of its data file.
    pub chunk_index: u64,
    /// Its data file.
    pub file_index: u64,
    /// `index` of its first frame, when listed.
    pub from_index: Option<u64>,
    /// Whether it succeeded, when listed.
    pub success: Option<bool>,
    /// Its seed, when listed.
    pub seed: Option<u64>,
    /// Why it ended, when listed.
    pub reason: Option<String>,
    /// Trial time [s], when listed.
    pub duration_s: Option<f64>,
}

/// What `meta/` says about a dataset.
#[derive(Clone, Debug)]
pub struct DatasetSummary {
    /// The folder.
    pub dir: PathBuf,
    /// `meta/info.json` as read.
    pub info: serde_json::Value,
    /// `codebase_version`.
    pub codebase_version: String,
    /// `tacdiff_schema_version` (1 for a dataset written before it existed).
    pub schema_version: u64,
    /// What `action.equivalent` is expressed against; `None`: the dataset has no such column.
    pub equivalent: Option<EquivalentSpec>,
    /// `fps`.
    pub fps: u64,
    /// `robot_type`.
    pub robot_type: String,
    /// `total_frames`.
    pub total_frames: u64,
    /// Task strings, by task index.
    pub tasks: Vec<String>,
    /// The episodes, in order.
    pub episodes: Vec<EpisodeSummary>,
    /// Data files.
    pub data_files: Vec<PathBuf>,
    /// Finished episodes of an interrupted collection, not yet in the metadata (`.staging/`).
    pub staged: usize,
    /// Size of the folder [bytes].
    pub bytes: u64,
}

impl DatasetSummary {
    /// Successful episodes (those listed as such).
    pub fn successes(&self) -> usize {
        self.episodes.iter().filter(|e| e.success == Some(true)).count()
    }
}

/// One episode's frames.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EpisodeFrames {
    /// Episode number.
    pub episode_index: u64,
    /// Seed, when listed.
    pub seed: Option<u64>,
    /// Whether it succeeded.
    pub success: bool,
    /// `timestamp` [s].
    pub time_s: Vec<f32>,
    /// `observation.state`.
    pub state: Vec<[f32; OBSERVATION_LEN]>,
    /// `action` (F_ff).
    pub action: Vec<[f32; ACTION_LEN]>,
    /// `action.equivalent` (a_eq); empty where the dataset has no such column.
    pub equivalent: Vec<[f32; ACTION_LEN]>,
    /// `observation.pose` (TCP in the nominal hole frame); empty in datasets before schema
    /// version 3.
    pub pose: Vec<[f32; POSE_LEN]>,
    /// `primitive`.
    pub primitive: Vec<String>,
    /// `phase` (the primitive's label where a dataset has no such column).
    pub phase: Vec<String>,
}

fn ints(batches: &[RecordBatch], name: &str, path: &Path) -> Result<Option<Vec<u64>>> {
    let mut out = Vec::new();
    for b in batches {
        let Some(c) = b.column_by_name(name) else { return Ok(None) };
        match c.data_type() {
            DataType::Int64 => {
                out.extend(c.as_primitive::<Int64Type>().iter().map(|v| v.unwrap_or(0) as u64))
            }
            DataType::UInt64 => out.extend(c.as_primitive::<UInt64Type>().iter().map(|v| v.unwrap_or(0))),
            t => return Err(invalid(path, format!("column `{name}` is {t}, not an integer"))),
        }
    }
    Ok(Some(out))
}

fn required_ints(batches: &[RecordBatch], name: &str, path: &Path) -> Result<Vec<u64>> {
    ints(batches, name, path)?.ok_or_else(|| invalid(path, format!("no column `{name}`")))
}

fn bools(batches: &[RecordBatch], name: &str) -> Option<Vec<bool>> {
    let mut out = Vec::new();
    for b in batches {
        let c = b.column_by_name(name)?.as_boolean_opt()?;
        out.extend(c.iter().map(|v| v.unwrap_or(false)));
    }
    Some(out)
}

fn strings(batches: &[RecordBatch], name: &str) -> Option<Vec<String>> {
    let mut out = Vec::new();
    for b in batches {
        let c = b.column_by_name(name)?;
        if let Some(s) = c.as_string_opt::<i32>() {
            out.extend(s.iter().map(|v| v.unwrap_or_default().to_string()));
        } else {
            let s = c.as_string_opt::<i64>()?;
            out.extend(s.iter().map(|v| v.unwrap_or_default().to_string()));
        }
    }
    Some(out)
}

fn floats(batches: &[RecordBatch], name: &str) -> Option<Vec<f64>> {
    let mut out = Vec::new();
    for b in batches {
        let c = b.column_by_name(name)?.as_primitive_opt::<Float64Type>()?;
        out.extend(c.iter().map(|v| v.unwrap_or(f64::NAN)));
    }
    Some(out)
}

/// Reads `meta/info.json`, `meta/tasks.parquet` and the episodes file of a LeRobot v3.0 dataset.
pub fn read_summary(dir: &Path) -> Result<DatasetSummary> {
    let info_path = dir.join("meta/info.json");
    if !dir.is_dir() {
        return Err(invalid(dir, "no such folder"));
    }
    if !info_path.is_file() {
        let hint = if dir.join(STAGING_DIR).is_dir() {
            "; it holds an interrupted collection: run `tacdiff collect` again to finish it"
        } else {
            ""
        };
        return Err(invalid(dir, format!("not a LeRobot dataset: no meta/info.json{hint}")));
    }
    let text = std::fs::read_to_string(&info_path).map_err(io(&info_path))?;
    let info: serde_json::Value = serde_json::from_str(&text).map_err(json(&info_path))?;
    let str_of = |k: &str| info.get(k).and_then(|v| v.as_str()).map(str::to_string);
    let codebase_version =
        str_of("codebase_version").ok_or_else(|| invalid(&info_path, "no `codebase_version`"))?;
    if codebase_version != "v3.0" {
        return Err(invalid(
            &info_path,
            format!("codebase_version {codebase_version}: only the v3.0 layout is read"),
        ));
    }
    let fps =
        info.get("fps").and_then(|v| v.as_u64()).ok_or_else(|| invalid(&info_path, "no integer `fps`"))?;
    let schema_version = match info.get(SCHEMA_VERSION_KEY) {
        None => 1,
        Some(v) => match v.as_u64() {
            Some(n @ 1..=SCHEMA_VERSION) => n,
            Some(n) => {
                return Err(invalid(
                    &info_path,
                    format!(
                        "{SCHEMA_VERSION_KEY} {n}: this tacdiff reads versions 1 to {SCHEMA_VERSION}; \
                         the dataset was written by a newer one"
                    ),
                ));
            }
            None => {
                return Err(invalid(
                    &info_path,
                    format!("{SCHEMA_VERSION_KEY} {v} is not a positive integer"),
                ));
            }
        },
    };
    let equivalent = match info.get(EQUIVALENT_KEY) {
        Some(v) if schema_version >= 2 => Some(
            serde_json::from_value::<EquivalentSpec>(v.clone())
                .map_err(|e| invalid(&info_path, format!("`{EQUIVALENT_KEY}`: {e}")))?,
        ),
        _ => None,
    };
    let total_frames = info.get("total_frames").and_then(|v| v.as_u64()).unwrap_or(0);
    let robot_type = str_of("robot_type").unwrap_or_default();

    let tasks_path = dir.join("meta/tasks.parquet");
    let tasks = if tasks_path.is_file() {
        strings(&read_all(&tasks_path)?, "task")
            .ok_or_else(|| invalid(&tasks_path, "no string column `task`"))?
    } else {
        Vec::new()
    };

    let ep_dir = dir.join("meta/episodes");
    let mut ep_files = Vec::new();
    if ep_dir.is_dir() {
        let mut chunks: Vec<PathBuf> =
            std::fs::read_dir(&ep_dir).map_err(io(&ep_dir))?.flatten().map(|e| e.path()).collect();
        chunks.sort();
        for c in chunks.into_iter().filter(|c| c.is_dir()) {
            let mut files: Vec<PathBuf> = std::fs::read_dir(&c)
                .map_err(io(&c))?
                .flatten()
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|e| e == "parquet"))
                .collect();
            files.sort();
            ep_files.extend(files);
        }
    }
    let mut episodes = Vec::new();
    for path in &ep_files {
        let b = read_all(path)?;
        for c in EPISODE_COLUMNS {
            if b.first().is_some_and(|b| b.column_by_name(c).is_none()) {
                return Err(invalid(path, format!("no column `{c}`")));
            }
        }
        let idx = required_ints(&b, ep_col::EPISODE_INDEX, path)?;
        let len = required_ints(&b, ep_col::LENGTH, path)?;
        let chunk = required_ints(&b, ep_col::DATA_CHUNK, path)?;
        let file = required_ints(&b, ep_col::DATA_FILE, path)?;
        let from = ints(&b, ep_col::FROM, path)?;
        let seed = ints(&b, ep_col::SEED, path)?;
        let success = bools(&b, ep_col::SUCCESS);
        let reason = strings(&b, ep_col::REASON);
        let duration = floats(&b, ep_col::DURATION);
        for i in 0..idx.len() {
            episodes.push(EpisodeSummary {
                episode_index: idx[i],
                length: len[i],
                chunk_index: chunk[i],
                file_index: file[i],
                from_index: from.as_ref().map(|v| v[i]),
                success: success.as_ref().map(|v| v[i]),
                seed: seed.as_ref().map(|v| v[i]),
                reason: reason.as_ref().map(|v| v[i].clone()),
                duration_s: duration.as_ref().map(|v| v[i]),
            });
        }
    }
    episodes.sort_by_key(|e| e.episode_index);
    let mut data_files: Vec<PathBuf> =
        episodes.iter().map(|e| data_file_path(dir, e.chunk_index, e.file_index)).collect();
    data_files.dedup();
    let staged = std::fs::read_dir(dir.join(STAGING_DIR))
        .map_or(0, |d| d.flatten().filter(|e| e.path().extension().is_some_and(|x| x == "parquet")).count());
    Ok(DatasetSummary {
        dir: dir.to_path_buf(),
        info,
        codebase_version,
        schema_version,
        equivalent,
        fps,
        robot_type,
        total_frames,
        tasks,
        episodes,
        data_files,
        staged,
        bytes: folder_size(dir),
    })
}

fn frames_from(batches: &[RecordBatch], path: &Path, episode: u64) -> Result<EpisodeFrames> {
    let mut f = EpisodeFrames { episode_index: episode, ..Default::default() };
    for b in batches {
        let col =
            |name: &str| b.column_by_name(name).ok_or_else(|| invalid(path, format!("no column `{name}`")));
        let eps = col(col::EPISODE_INDEX)?;
        let eps =
            eps.as_primitive_opt::<Int64Type>().ok_or_else(|| invalid(path, "episode_index is not int64"))?;
        let ts = col(col::TIMESTAMP)?;
        let ts =
            ts.as_primitive_opt::<Float32Type>().ok_or_else(|| invalid(path, "timestamp is not float32"))?;
        let list = |name: &str, n: usize| -> Result<Vec<f32>> {
            let c = col(name)?;
            let l = c
                .as_fixed_size_list_opt()
                .filter(|l| l.value_length() as usize == n)
                .ok_or_else(|| invalid(path, format!("`{name}` is not a fixed-size list of {n}")))?;
            let v = l
                .values()
                .as_primitive_opt::<Float32Type>()
                .ok_or_else(|| invalid(path, format!("`{name}` does not hold float32")))?;
            let start = l.offset() * n;
            Ok(v.values()[start..start + l.len() * n].to_vec())
        };
        let state = list(col::STATE, OBSERVATION_LEN)?;
        let action = list(col::ACTION, ACTION_LEN)?;
        let equivalent = match b.column_by_name(col::ACTION_EQUIVALENT) {
            Some(_) => Some(list(col::ACTION_EQUIVALENT, ACTION_LEN)?),
            None => None,
        };
        let pose = match b.column_by_name(col::POSE) {
            Some(_) => Some(list(col::POSE, POSE_LEN)?),
            None => None,
        };
        let prim = strings(std::slice::from_ref(b), col::PRIMITIVE)
            .unwrap_or_else(|| vec![String::new(); b.num_rows()]);
        // Datasets written before the phase column: the primitive is the phase.
        let phase = strings(std::slice::from_ref(b), col::PHASE).unwrap_or_else(|| prim.clone());
        let success = bools(std::slice::from_ref(b), col::SUCCESS);
        for i in 0..b.num_rows() {
            if eps.value(i) as u64 != episode {
                continue;
            }
            f.time_s.push(ts.value(i));
            let mut s = [0.0f32; OBSERVATION_LEN];
            s.copy_from_slice(&state[i * OBSERVATION_LEN..(i + 1) * OBSERVATION_LEN]);
            f.state.push(s);
            let mut a = [0.0f32; ACTION_LEN];
            a.copy_from_slice(&action[i * ACTION_LEN..(i + 1) * ACTION_LEN]);
            f.action.push(a);
            if let Some(e) = &equivalent {
                let mut a = [0.0f32; ACTION_LEN];
                a.copy_from_slice(&e[i * ACTION_LEN..(i + 1) * ACTION_LEN]);
                f.equivalent.push(a);
            }
            if let Some(p) = &pose {
                let mut a = [0.0f32; POSE_LEN];
                a.copy_from_slice(&p[i * POSE_LEN..(i + 1) * POSE_LEN]);
                f.pose.push(a);
            }
            f.primitive.push(prim[i].clone());
            f.phase.push(phase[i].clone());
            if let Some(s) = &success {
                f.success = s[i];
            }
        }
    }
    Ok(f)
}

/// Reads one episode's frames.
pub fn read_episode(dir: &Path, episode: u64) -> Result<EpisodeFrames> {
    let summary = read_summary(dir)?;
    let Some(ep) = summary.episodes.iter().find(|e| e.episode_index == episode) else {
        let n = summary.episodes.len();
        let range = if n == 0 { "none".to_string() } else { format!("0 to {}", n - 1) };
        return Err(invalid(dir, format!("no episode {episode}: the dataset has {n} episodes ({range})")));
    };
    let path = data_file_path(dir, ep.chunk_index, ep.file_index);
    if !path.is_file() {
        return Err(invalid(&path, format!("data file of episode {episode} is missing")));
    }
    // Episodes lie one row group each, in order: try the expected row group first.
    let rg = summary
        .episodes
        .iter()
        .filter(|e| {
            e.chunk_index == ep.chunk_index && e.file_index == ep.file_index && e.episode_index < episode
        })
        .count();
    let (_, row_groups) = footer(&path)?;
    let mut frames = if rg < row_groups {
        frames_from(&read_row_group(&path, rg)?, &path, episode)?
    } else {
        EpisodeFrames::default()
    };
    if frames.time_s.len() as u64 != ep.length {
        frames = frames_from(&read_all(&path)?, &path, episode)?;
    }
    if frames.time_s.len() as u64 != ep.length {
        return Err(invalid(
            &path,
            format!(
                "episode {episode}: {} frames where the episodes file lists {}",
                frames.time_s.len(),
                ep.length
            ),
        ));
    }
    frames.episode_index = episode;
    frames.seed = ep.seed;
    if let Some(s) = ep.success {
        frames.success = s;
    }
    Ok(frames)
}
