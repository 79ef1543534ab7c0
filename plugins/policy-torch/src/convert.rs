//! Weights between a [`Model`] (what every backend loads and the safetensors file holds) and a
//! libtorch [`VarStore`]. Matching is by name; a name on one side only is an error, so a layout
//! drift between the two crates cannot go unnoticed.

use crate::TorchError;
use std::collections::BTreeMap;
use tacdiff_diffusion_model::{Model, ModelConfig};
use tch::nn::VarStore;
use tch::{Kind, Tensor};

/// Copies the model's tensors into the store's variables of the same names.
pub fn load_into(vs: &VarStore, model: &Model) -> Result<(), TorchError> {
    let mut vars = vs.variables();
    for (name, shape, data) in model.tensors() {
        if name.starts_with("norm.") {
            continue;
        }
        let Some(mut v) = vars.remove(&name) else {
            return Err(crate::TorchEngineError::Layout(format!(
                "the torch module has no variable `{name}`"
            ))
            .into());
        };
        let dims: Vec<i64> = shape.iter().map(|d| *d as i64).collect();
        if v.size() != dims {
            return Err(crate::TorchEngineError::Layout(format!(
                "`{name}`: torch shape {:?}, file shape {dims:?}",
                v.size()
            ))
            .into());
        }
        tch::no_grad(|| v.copy_(&Tensor::from_slice(data).reshape(&dims[..]).to_device(v.device())));
    }
    if let Some(name) = vars.keys().next() {
        return Err(crate::TorchEngineError::Layout(format!(
            "the model file has no tensor for torch variable `{name}`"
        ))
        .into());
    }
    Ok(())
}

/// Reads the store back into a [`Model`] of `config` (normalisation statistics from `norm`
/// when the config asks for them).
pub fn model_from(
    vs: &VarStore,
    config: &ModelConfig,
    norm: Option<[Vec<f32>; 4]>,
) -> Result<Model, TorchError> {
    let mut tensors: BTreeMap<String, (Vec<usize>, Vec<f32>)> = BTreeMap::new();
    for (name, t) in vs.variables() {
        let shape: Vec<usize> = t.size().iter().map(|d| *d as usize).collect();
        let flat = t.detach().to_kind(Kind::Float).to_device(tch::Device::Cpu).flatten(0, -1);
        let data = Vec::<f32>::try_from(&flat)
            .map_err(|source| crate::TorchEngineError::Read { name: name.to_string(), source })?;
        tensors.insert(name, (shape, data));
    }
    if let Some(parts) = norm {
        let names = tacdiff_diffusion_model::layout::names::NORM;
        for (n, v) in names.iter().zip(parts) {
            tensors.insert((*n).to_string(), (vec![v.len()], v));
        }
    }
    Ok(Model::from_tensors(config, &tensors)?)
}
