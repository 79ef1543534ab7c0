//! Parquet and JSON file I/O shared by the writer and the readers: atomic writes (`NAME.tmp`,
//! synced, renamed), footers, and reads that turn the parquet crate's panics on corrupt pages
//! into errors.

use crate::error::{Result, arrow, invalid, io, json, pq};
use arrow_array::RecordBatch;
use arrow_schema::SchemaRef;
use parquet::arrow::ArrowWriter;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::basic::Compression;
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use serde::Deserialize;
use std::collections::HashMap;
use std::fs::File;
use std::path::{Path, PathBuf};

pub(crate) fn tmp_of(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(".tmp");
    PathBuf::from(s)
}

pub(crate) fn props(kv: Vec<KeyValue>) -> WriterProperties {
    WriterProperties::builder()
        .set_compression(Compression::SNAPPY)
        .set_max_row_group_row_count(None)
        .set_max_row_group_bytes(None)
        .set_created_by(format!("tacdiff-recorder {}", env!("CARGO_PKG_VERSION")))
        .set_key_value_metadata(Some(kv))
        .build()
}

pub(crate) fn sync_and_rename(tmp: &Path, path: &Path) -> Result<()> {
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

pub(crate) fn write_json_atomic(path: &Path, value: &serde_json::Value) -> Result<()> {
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

/// Every batch of a whole file.
pub(crate) fn read_all(path: &Path) -> Result<Vec<RecordBatch>> {
    let reader = open_reader(path)?.with_batch_size(1 << 20).build().map_err(pq(path))?;
    decode_all(path, reader)
}

/// The footer entry `key` of a file, parsed as JSON.
pub(crate) fn kv_json<T: for<'de> Deserialize<'de>>(
    kv: &HashMap<String, String>,
    key: &str,
    path: &Path,
) -> Result<T> {
    let text = kv
        .get(key)
        .ok_or_else(|| invalid(path, format!("no `{key}` footer entry: not written by tacdiff-recorder")))?;
    serde_json::from_str(text).map_err(json(path))
}
