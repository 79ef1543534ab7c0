//! Weight files: safetensors (F32 tensors named as in [`crate::layout`], or F16 to halve a large
//! model's file: read back as f32, each weight then rounded to 11 significant bits) with the config
//! as JSON beside it (`model.safetensors` -> `model.json`) and also in the file's metadata under
//! `tacdiff.config`. On load the JSON file beside wins; without it the metadata is used.

use crate::{Model, ModelConfig, ModelError};
use safetensors::SafeTensors;
use safetensors::tensor::{Dtype, TensorView};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

/// Metadata key holding the config JSON.
pub const CONFIG_METADATA_KEY: &str = "tacdiff.config";

/// The element type a weight file stores.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WeightDtype {
    /// 32-bit floats: the weights exactly.
    F32,
    /// 16-bit floats (IEEE half): half the size, each weight rounded to nearest.
    F16,
}

impl WeightDtype {
    fn of(d: Dtype) -> Option<Self> {
        match d {
            Dtype::F32 => Some(Self::F32),
            Dtype::F16 => Some(Self::F16),
            _ => None,
        }
    }
}

/// A tensor's values as f32, from F32 or F16 little-endian bytes.
fn decode(dtype: WeightDtype, data: &[u8]) -> Vec<f32> {
    match dtype {
        WeightDtype::F32 => {
            data.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect()
        }
        WeightDtype::F16 => {
            data.chunks_exact(2).map(|b| half::f16::from_le_bytes([b[0], b[1]]).to_f32()).collect()
        }
    }
}

/// The config file that belongs to a weight file.
pub fn config_path(weights: &Path) -> PathBuf {
    weights.with_extension("json")
}

fn io_err(path: &Path, source: std::io::Error) -> ModelError {
    ModelError::Io { path: path.display().to_string(), source }
}

fn read_err(path: &Path, e: tacdiff_core::files::ReadError) -> ModelError {
    let kind = if e.not_found { std::io::ErrorKind::NotFound } else { std::io::ErrorKind::InvalidInput };
    io_err(path, std::io::Error::new(kind, e.message))
}

/// Reads a model file (weights or ONNX graph): a regular file of at most
/// [`tacdiff_core::files::MODEL_FILE_MAX_BYTES`], so that a FIFO or `/dev/zero` is refused at once.
pub fn read_model_file(path: &Path) -> Result<Vec<u8>, ModelError> {
    tacdiff_core::files::read_bytes(path, tacdiff_core::files::MODEL_FILE_MAX_BYTES)
        .map_err(|e| read_err(path, e))
}

/// The weights file's bytes and, when present, the text and name of the model.json beside it.
type WeightsAndConfig = (Vec<u8>, Option<(String, String)>);

fn read_with_config(path: &Path) -> Result<WeightsAndConfig, ModelError> {
    let bytes = read_model_file(path)?;
    let cfg_path = config_path(path);
    let json = match tacdiff_core::files::read_text(&cfg_path) {
        Ok(text) => Some((text, cfg_path.display().to_string())),
        Err(e) if e.not_found => None,
        Err(e) => return Err(read_err(&cfg_path, e)),
    };
    Ok((bytes, json))
}

impl Model {
    /// Loads `path` (safetensors) and its config.
    pub fn load(path: &Path) -> Result<Self, ModelError> {
        let (bytes, json) = read_with_config(path)?;
        Self::from_safetensors_bytes(
            &bytes,
            json.as_ref().map(|(t, p)| (t.as_str(), p.as_str())),
            &path.display().to_string(),
        )
    }

    /// Parses safetensors bytes; `config` is (JSON text, its origin) or None to use the
    /// metadata.
    pub fn from_safetensors_bytes(
        bytes: &[u8],
        config: Option<(&str, &str)>,
        origin: &str,
    ) -> Result<Self, ModelError> {
        let (cfg, st) = checked(bytes, config, origin)?;
        let mut tensors = BTreeMap::new();
        for (name, view) in st.iter() {
            if name.ends_with("num_batches_tracked") {
                continue;
            }
            let dtype = WeightDtype::of(view.dtype()).ok_or_else(|| ModelError::Dtype {
                name: name.to_string(),
                dtype: format!("{:?}", view.dtype()),
            })?;
            tensors.insert(name.to_string(), (view.shape().to_vec(), decode(dtype, view.data())));
        }
        Self::from_tensors(&cfg, &tensors)
    }

    /// Serialises to safetensors bytes (config in the metadata), F32.
    pub fn to_safetensors_bytes(&self) -> Result<Vec<u8>, ModelError> {
        self.to_safetensors_bytes_as(WeightDtype::F32)
    }

    /// Serialises to safetensors bytes storing every tensor as `dtype`.
    pub fn to_safetensors_bytes_as(&self, dtype: WeightDtype) -> Result<Vec<u8>, ModelError> {
        let encode = |d: &[f32]| -> Vec<u8> {
            match dtype {
                WeightDtype::F32 => d.iter().flat_map(|v| v.to_le_bytes()).collect(),
                WeightDtype::F16 => d.iter().flat_map(|v| half::f16::from_f32(*v).to_le_bytes()).collect(),
            }
        };
        let bytes: Vec<(String, Vec<usize>, Vec<u8>)> =
            self.tensors().into_iter().map(|(n, s, d)| (n, s, encode(d))).collect();
        let st_dtype = match dtype {
            WeightDtype::F32 => Dtype::F32,
            WeightDtype::F16 => Dtype::F16,
        };
        let mut views = Vec::with_capacity(bytes.len());
        for (n, s, d) in &bytes {
            let v = TensorView::new(st_dtype, s.clone(), d)
                .map_err(|e| ModelError::Corrupt { path: n.clone(), reason: format!("{e:?}") })?;
            views.push((n.clone(), v));
        }
        let meta: HashMap<String, String> = [(CONFIG_METADATA_KEY.to_string(), self.config.to_json())].into();
        safetensors::serialize(views, Some(meta))
            .map_err(|e| ModelError::Corrupt { path: "<serialise>".into(), reason: format!("{e:?}") })
    }

    /// Writes `path` (safetensors, F32) and the config JSON beside it.
    pub fn save(&self, path: &Path) -> Result<(), ModelError> {
        self.save_as(path, WeightDtype::F32)
    }

    /// Writes `path` (safetensors, every tensor as `dtype`) and the config JSON beside it.
    pub fn save_as(&self, path: &Path, dtype: WeightDtype) -> Result<(), ModelError> {
        let bytes = self.to_safetensors_bytes_as(dtype)?;
        std::fs::write(path, bytes).map_err(|e| io_err(path, e))?;
        let cfg = config_path(path);
        std::fs::write(&cfg, self.config.to_json() + "\n").map_err(|e| io_err(&cfg, e))
    }
}

/// The config of `path` (safetensors) and of the file beside it, checked against the weights'
/// header (every tensor the config implies present with its shape, F32 or F16) as [`Model::load`]
/// does, without building the model.
pub fn check_model_file(path: &Path) -> Result<ModelConfig, ModelError> {
    let (bytes, json) = read_with_config(path)?;
    let origin = path.display().to_string();
    let (cfg, st) = checked(&bytes, json.as_ref().map(|(t, p)| (t.as_str(), p.as_str())), &origin)?;
    if let Some((name, view)) =
        st.iter().find(|(n, v)| !n.ends_with("num_batches_tracked") && WeightDtype::of(v.dtype()).is_none())
    {
        return Err(ModelError::Dtype { name: name.to_string(), dtype: format!("{:?}", view.dtype()) });
    }
    Ok(cfg)
}

/// The header parsed, the config read and checked against the tensors' shapes.
fn checked<'a>(
    bytes: &'a [u8],
    config: Option<(&str, &str)>,
    origin: &str,
) -> Result<(ModelConfig, SafeTensors<'a>), ModelError> {
    let corrupt = |reason: String| ModelError::Corrupt { path: origin.to_string(), reason };
    let (_, meta) = SafeTensors::read_metadata(bytes).map_err(|e| corrupt(format!("{e:?}")))?;
    let st = SafeTensors::deserialize(bytes).map_err(|e| corrupt(format!("{e:?}")))?;
    let cfg = match config {
        Some((text, from)) => ModelConfig::from_json(text, from)?,
        None => {
            let text =
                meta.metadata().as_ref().and_then(|m| m.get(CONFIG_METADATA_KEY)).ok_or_else(|| {
                    ModelError::Config(format!(
                        "{origin}: no config: neither {} nor metadata key `{CONFIG_METADATA_KEY}`",
                        config_path(Path::new(origin)).display()
                    ))
                })?;
            ModelConfig::from_json(text, &format!("{origin} (metadata)"))?
        }
    };
    // A model whose observation input is not as wide as the config says is reported as such.
    if let Some(shape) = st.tensor("x_embed_nn.0.weight").ok().map(|v| v.shape().to_vec())
        && shape.len() == 2
        && shape[1] != cfg.obs_dim
    {
        return Err(ModelError::Config(format!(
            "{origin}: the observation embedding takes {} values per observation ({} inputs), the config says {} ({} inputs)",
            shape[1],
            shape[1] * cfg.n_obs,
            cfg.obs_dim,
            cfg.input_width()
        )));
    }
    // Every tensor the config implies must be in the file with that exact shape before any
    // memory is set aside for the model, so a config that disagrees with its weights is a
    // clear error, not a large allocation.
    for spec in crate::layout::tensor_specs(&cfg) {
        let view = st.tensor(&spec.name).map_err(|_| ModelError::MissingWeight(spec.name.clone()))?;
        if view.shape() != spec.shape.as_slice() {
            return Err(ModelError::Shape {
                name: spec.name.clone(),
                found: view.shape().to_vec(),
                expected: spec.shape.clone(),
            });
        }
    }
    Ok((cfg, st))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_config_wider_than_its_weights_is_refused_before_allocating() {
        let small = Model::zeros(&ModelConfig::with_hidden(8)).expect("model");
        let bytes = small.to_safetensors_bytes().expect("bytes");
        // 4096 wide passes the config's bound, but the file holds 8-wide tensors.
        let cfg = ModelConfig::with_hidden(4096).to_json();
        let e = Model::from_safetensors_bytes(&bytes, Some((&cfg, "model.json")), "model.safetensors").err();
        match e {
            Some(ModelError::Shape { found, expected, .. }) => {
                assert_ne!(found, expected);
                assert!(expected.contains(&4096), "{expected:?}");
            }
            other => panic!("expected a shape error, got {other:?}"),
        }
        // Beyond the bound the config itself is refused.
        let huge = ModelConfig::with_hidden(1 << 16).to_json();
        let e = Model::from_safetensors_bytes(&bytes, Some((&huge, "model.json")), "model.safetensors").err();
        assert!(
            matches!(&e, Some(ModelError::Config(m)) if m.contains("hidden = 65536 (must be 1..=4096)")),
            "{e:?}"
        );
    }

    #[cfg(unix)]
    #[test]
    fn a_device_is_not_read_as_a_model() {
        let e = Model::load(Path::new("/dev/zero")).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(e.contains("/dev/zero") && e.contains("character device"), "{e}");
    }
}
