//! Reading and writing the optimised values in a task's tree: the primitive's first action node,
//! its parameters by the space's names and indices.

use crate::{ExperimentError, Space};
use tacdiff_core::params::{ParamValue, Params};
use tacdiff_core::task::LoadedTask;
use tacdiff_core::tree::load::NodeKind;

/// The parameters of the first action node running `primitive`.
pub(crate) fn target_params<'a>(
    task: &'a LoadedTask,
    primitive: &str,
) -> Result<&'a Params, ExperimentError> {
    task.tree
        .nodes
        .iter()
        .find_map(|n| match &n.kind {
            NodeKind::Action { primitive: p, params, .. } if p == primitive => Some(params),
            _ => None,
        })
        .ok_or_else(|| ExperimentError::NoTarget(primitive.to_string()))
}

/// The same, to change.
fn target_params_mut<'a>(
    task: &'a mut LoadedTask,
    primitive: &str,
) -> Result<&'a mut Params, ExperimentError> {
    task.tree
        .nodes
        .iter_mut()
        .find_map(|n| match &mut n.kind {
            NodeKind::Action { primitive: p, params, .. } if p == primitive => Some(params),
            _ => None,
        })
        .ok_or_else(|| ExperimentError::NoTarget(primitive.to_string()))
}

/// Current values of the space's dimensions in the task's tree (the optimiser's start).
pub fn current_values(task: &LoadedTask, space: &Space) -> Result<Vec<f64>, ExperimentError> {
    let params = target_params(task, &space.primitive)?;
    space
        .dims
        .iter()
        .map(|d| {
            let v = params.value(&d.param).ok_or_else(|| ExperimentError::Parameter {
                param: d.param.clone(),
                problem: format!("`{}` in the tree sets no such parameter", space.primitive),
            })?;
            match (v, d.indices.first()) {
                (ParamValue::Scalar(x), None) => Ok(*x),
                (ParamValue::Vector(xs), Some(&i)) => xs.get(i).copied().ok_or_else(|| {
                    ExperimentError::Parameter { param: d.param.clone(), problem: format!("no index {i}") }
                }),
                _ => Err(ExperimentError::Parameter {
                    param: d.param.clone(),
                    problem: "scalar/vector mismatch".into(),
                }),
            }
        })
        .collect()
}

/// A copy of `task` with the space's values set in its tree.
pub fn with_values(task: &LoadedTask, space: &Space, values: &[f64]) -> Result<LoadedTask, ExperimentError> {
    let mut t = task.clone();
    let params = target_params_mut(&mut t, &space.primitive)?;
    for (d, &x) in space.dims.iter().zip(values) {
        let mut entry = params.value(&d.param).cloned().ok_or_else(|| ExperimentError::Parameter {
            param: d.param.clone(),
            problem: "not set in the tree".into(),
        })?;
        match &mut entry {
            ParamValue::Scalar(s) => *s = x,
            ParamValue::Vector(v) => {
                for &i in &d.indices {
                    if let Some(e) = v.get_mut(i) {
                        *e = x;
                    }
                }
            }
            _ => {
                return Err(ExperimentError::Parameter {
                    param: d.param.clone(),
                    problem: "not numeric".into(),
                });
            }
        }
        params.set(&d.param, entry);
    }
    Ok(t)
}

/// The best values as a YAML mapping of the primitive's parameters (vectors in full, from the
/// task's tree with the values set), for pasting into a tree file.
pub fn values_yaml(task: &LoadedTask, space: &Space, values: &[f64]) -> Result<String, ExperimentError> {
    let t = with_values(task, space, values)?;
    let params = target_params(&t, &space.primitive)?;
    let touched: std::collections::BTreeSet<&str> = space.dims.iter().map(|d| d.param.as_str()).collect();
    let mut out = serde_yaml::Mapping::new();
    for (k, v) in params.iter() {
        if touched.contains(k.as_str()) {
            let val = match v {
                ParamValue::Scalar(x) => serde_yaml::Value::from(round(*x)),
                ParamValue::Vector(xs) => serde_yaml::Value::Sequence(
                    xs.iter().map(|x| serde_yaml::Value::from(round(*x))).collect(),
                ),
                _ => continue,
            };
            out.insert(serde_yaml::Value::from(k.as_str()), val);
        }
    }
    Ok(serde_yaml::to_string(&out)?)
}

pub(crate) fn round(x: f64) -> f64 {
    (x * 1e4).round() / 1e4
}
