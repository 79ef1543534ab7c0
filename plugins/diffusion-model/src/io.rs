//! Weight files: safetensors (F32 tensors named as in [`crate::layout`]) with the config as JSON
//! beside it (`model.safetensors` -> `model.json`) and also in the file's metadata under
//! `tacdiff.config`. On load the JSON file beside wins; without it the metadata is used.

use crate::{Model, ModelConfig, ModelError};
use safetensors::SafeTensors;
use safetensors::tensor::{Dtype, TensorView};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

/// Metadata key holding the config JSON.
pub const CONFIG_METADATA_KEY: &str = "tacdiff.config";

/// The config file that belongs to a weight file.
pub fn config_path(weights: &Path) -> PathBuf {
    weights.with_extension("json")
}

fn io_err(path: &Path, source: std::io::Error) -> ModelError {
    ModelError::Io { path: path.display().to_string(), source }
}

impl Model {
    /// Loads `path` (safetensors) and its config.
    pub fn load(path: &Path) -> Result<Self, ModelError> {
        let bytes = std::fs::read(path).map_err(|e| io_err(path, e))?;
        let cfg_path = config_path(path);
        let json = match std::fs::read_to_string(&cfg_path) {
            Ok(text) => Some((text, cfg_path.display().to_string())),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
            Err(e) => return Err(io_err(&cfg_path, e)),
        };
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
        let mut tensors = BTreeMap::new();
        for (name, view) in st.iter() {
            if name.ends_with("num_batches_tracked") {
                continue;
            }
            if view.dtype() != Dtype::F32 {
                return Err(ModelError::Dtype {
                    name: name.to_string(),
                    dtype: format!("{:?}", view.dtype()),
                });
            }
            let data: Vec<f32> =
                view.data().chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
            tensors.insert(name.to_string(), (view.shape().to_vec(), data));
        }
        // A model whose observation input is not as wide as the config says is reported as such.
        if let Some((shape, _)) = tensors.get("x_embed_nn.0.weight")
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
        Self::from_tensors(&cfg, &tensors)
    }

    /// Serialises to safetensors bytes (config in the metadata).
    pub fn to_safetensors_bytes(&self) -> Result<Vec<u8>, ModelError> {
        let bytes: Vec<(String, Vec<usize>, Vec<u8>)> = self
            .tensors()
            .into_iter()
            .map(|(n, s, d)| (n, s, d.iter().flat_map(|v| v.to_le_bytes()).collect()))
            .collect();
        let mut views = Vec::with_capacity(bytes.len());
        for (n, s, d) in &bytes {
            let v = TensorView::new(Dtype::F32, s.clone(), d)
                .map_err(|e| ModelError::Corrupt { path: n.clone(), reason: format!("{e:?}") })?;
            views.push((n.clone(), v));
        }
        let meta: HashMap<String, String> = [(CONFIG_METADATA_KEY.to_string(), self.config.to_json())].into();
        safetensors::serialize(views, Some(meta))
            .map_err(|e| ModelError::Corrupt { path: "<serialise>".into(), reason: format!("{e:?}") })
    }

    /// Writes `path` (safetensors) and the config JSON beside it.
    pub fn save(&self, path: &Path) -> Result<(), ModelError> {
        let bytes = self.to_safetensors_bytes()?;
        std::fs::write(path, bytes).map_err(|e| io_err(path, e))?;
        let cfg = config_path(path);
        std::fs::write(&cfg, self.config.to_json() + "\n").map_err(|e| io_err(&cfg, e))
    }
}
