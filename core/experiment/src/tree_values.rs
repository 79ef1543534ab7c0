//! Reading and writing the optimised values in a task's tree: the primitive's first action node,
//! its parameters by the space's names and indices.

use crate::{ExperimentError, Space};
use std::collections::BTreeMap;
use tacdiff_core::params::ParamValue;
use tacdiff_core::task::LoadedTask;
use tacdiff_core::tree::load::NodeKind;

/// Index of the first action node running `primitive`.
pub(crate) fn target_node(task: &LoadedTask, primitive: &str) -> Result<usize, ExperimentError> {
    task.tree
        .nodes
        .iter()
        .position(|n| matches!(&n.kind, NodeKind::Action { primitive: p, .. } if p == primitive))
        .ok_or_else(|| ExperimentError::NoTarget(primitive.to_string()))
}

/// Current values of the space's dimensions in the task's tree (the optimiser's start).
pub fn current_values(task: &LoadedTask, space: &Space) -> Result<Vec<f64>, ExperimentError> {
    let node = target_node(task, &space.primitive)?;
    let NodeKind::Action { params, .. } = &task.tree.nodes[node].kind else {
        return Err(ExperimentError::NoTarget(space.primitive.clone()));
    };
    let map: BTreeMap<&String, &ParamValue> = params.iter().collect();
    space
        .dims
        .iter()
        .map(|d| {
            let v = map.get(&d.param).ok_or_else(|| ExperimentError::Parameter {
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
    let node = target_node(&t, &space.primitive)?;
    let NodeKind::Action { params, .. } = &mut t.tree.nodes[node].kind else {
        return Err(ExperimentError::NoTarget(space.primitive.clone()));
    };
    let mut map: BTreeMap<String, ParamValue> = params.iter().map(|(k, v)| (k.clone(), v.clone())).collect();
    for (d, &x) in space.dims.iter().zip(values) {
        let entry = map.get_mut(&d.param).ok_or_else(|| ExperimentError::Parameter {
            param: d.param.clone(),
            problem: "not set in the tree".into(),
        })?;
        match entry {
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
    }
    *params = tacdiff_core::params::Params::from_map(map);
    Ok(t)
}

/// The best values as a YAML mapping of the primitive's parameters (vectors in full, from the
/// task's tree with the values set), for pasting into a tree file.
pub fn values_yaml(task: &LoadedTask, space: &Space, values: &[f64]) -> Result<String, ExperimentError> {
    let t = with_values(task, space, values)?;
    let node = target_node(&t, &space.primitive)?;
    let NodeKind::Action { params, .. } = &t.tree.nodes[node].kind else {
        return Err(ExperimentError::NoTarget(space.primitive.clone()));
    };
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
