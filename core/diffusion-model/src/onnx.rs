//! Reads the authors' released ONNX graphs (the whole 58-call sampler unrolled, opset 11) as
//! native weights, for cross-checking. Feature `onnx`.
//!
//! What the graphs hold (found by inspecting them): the network's weights appear once, as
//! initializers named after the PyTorch parameters with the DDPM wrapper's prefix
//! (`nn_model.fc1.0.model.0.weight`, ...), and every unrolled call reads the same tensors (no
//! copies). The one exception is the time embedding's first layer (Linear(1, 128), no bias),
//! exported transposed as an anonymous `[1, 128]` initializer (`onnx::MatMul_*`) that every
//! call's MatMul before `Sin` reads (through `Identity` nodes). The sampler's coefficients are
//! scalar initializers `onnx::Mul_*`: 1/sqrt(alpha_i), (1 - alpha_i)/sqrt(1 - alpha_bar_i) and,
//! for i > 1, sqrt(beta_i), per step from i = T down to 1; the extra calls at i = 1 use
//! constants. Noise comes from `RandomNormalLike` nodes (the initial y, then one per step with
//! i > 1).

use crate::{Model, ModelConfig, ModelError};
use onnx_protobuf::{ModelProto, TensorProto};
use protobuf::Message;
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

/// The prefix of the DDPM wrapper's parameters.
pub const PREFIX: &str = "nn_model.";

/// A released graph read as a native model, with what was found on the way.
#[derive(Debug)]
pub struct OnnxImport {
    /// The model (config inferred from the shapes and the graph's structure).
    pub model: Model,
    /// Network calls in the graph (Erf nodes / 3: one per fc1..fc3 GELU).
    pub calls: usize,
    /// `RandomNormalLike` nodes (the initial y plus one z per step with i > 1, so T).
    pub random_normals: usize,
    /// The scalar `onnx::Mul_*` initializers, in file order (the schedule coefficients).
    pub schedule_constants: Vec<f32>,
    /// Nodes reading each weight (after resolving `Identity`), by parameter name.
    pub weight_uses: BTreeMap<String, usize>,
    /// Name of the initializer that held the time embedding's first layer.
    pub time1_source: String,
    /// Input width declared by the graph.
    pub input_width: usize,
    /// Total nodes.
    pub nodes: usize,
}

fn err(path: &Path, reason: impl Into<String>) -> ModelError {
    ModelError::Onnx { path: path.display().to_string(), reason: reason.into() }
}

fn floats(path: &Path, t: &TensorProto) -> Result<Vec<f32>, ModelError> {
    if t.data_type != 1 {
        return Err(err(
            path,
            format!("initializer {} has data type {}, expected FLOAT (1)", t.name, t.data_type),
        ));
    }
    let n = t.dims.iter().try_fold(1_i64, |n, d| n.checked_mul(*d));
    let Some(n) = n.filter(|_| t.dims.iter().all(|d| *d >= 0)) else {
        return Err(err(path, format!("initializer {} has dims {:?}", t.name, t.dims)));
    };
    let v: Vec<f32> = if !t.raw_data.is_empty() {
        t.raw_data.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect()
    } else {
        t.float_data.clone()
    };
    if v.len() as i64 != n {
        return Err(err(
            path,
            format!("initializer {} holds {} values for dims {:?}", t.name, v.len(), t.dims),
        ));
    }
    Ok(v)
}

/// Reads `path`.
pub fn import(path: &Path) -> Result<OnnxImport, ModelError> {
    let bytes = crate::io::read_model_file(path)?;
    let m = ModelProto::parse_from_bytes(&bytes).map_err(|e| err(path, format!("not an ONNX model: {e}")))?;
    let g = m.graph.as_ref().ok_or_else(|| err(path, "no graph"))?;

    let mut inits: HashMap<&str, &TensorProto> = HashMap::new();
    for t in &g.initializer {
        inits.insert(t.name.as_str(), t);
    }
    // Identity outputs resolve to their input.
    let mut alias: HashMap<&str, &str> = HashMap::new();
    let mut producer: HashMap<&str, usize> = HashMap::new();
    for (k, n) in g.node.iter().enumerate() {
        for o in &n.output {
            producer.insert(o.as_str(), k);
        }
        if n.op_type == "Identity"
            && let (Some(i), Some(o)) = (n.input.first(), n.output.first())
        {
            alias.insert(o.as_str(), i.as_str());
        }
    }
    let resolve = |s: &str| -> String {
        let mut cur: &str = s;
        for _ in 0..64 {
            match alias.get(cur) {
                Some(t) => cur = t,
                None => break,
            }
        }
        cur.to_string()
    };

    // Uses of every named weight.
    let mut weight_uses: BTreeMap<String, usize> = BTreeMap::new();
    for n in &g.node {
        if n.op_type == "Identity" {
            continue;
        }
        for i in &n.input {
            let r = resolve(i);
            if let Some(name) = r.strip_prefix(PREFIX) {
                *weight_uses.entry(name.to_string()).or_default() += 1;
            }
        }
    }

    // The time embedding's first layer: the MatMul weight feeding every Sin.
    let mut time1: Option<String> = None;
    for n in g.node.iter().filter(|n| n.op_type == "Sin") {
        let src = n.input.first().and_then(|i| producer.get(i.as_str())).map(|&k| &g.node[k]);
        let Some(mm) = src.filter(|mm| mm.op_type == "MatMul") else {
            return Err(err(path, "a Sin node is not fed by a MatMul"));
        };
        let w = mm.input.get(1).map(|s| resolve(s)).ok_or_else(|| err(path, "MatMul without weight"))?;
        if !inits.contains_key(w.as_str()) {
            return Err(err(path, format!("the time embedding's MatMul reads {w}, not an initializer")));
        }
        match &time1 {
            None => time1 = Some(w),
            Some(t) if *t == w => {}
            Some(t) => return Err(err(path, format!("time embeddings read different weights: {t} and {w}"))),
        }
    }
    let time1_source = time1.ok_or_else(|| err(path, "no time embedding (Sin) found"))?;

    let mut tensors: BTreeMap<String, (Vec<usize>, Vec<f32>)> = BTreeMap::new();
    let mut schedule_constants = Vec::new();
    for t in &g.initializer {
        if let Some(name) = t.name.strip_prefix(PREFIX) {
            let data = floats(path, t)?;
            let dims: Vec<usize> = t.dims.iter().map(|d| *d as usize).collect();
            tensors.insert(name.to_string(), (dims, data));
        } else if t.name.starts_with("onnx::Mul") && t.dims.is_empty() {
            schedule_constants.extend(floats(path, t)?);
        }
    }
    let t1 = inits.get(time1_source.as_str()).ok_or_else(|| err(path, "time weight vanished"))?;
    let t1v = floats(path, t1)?;
    // [1, E] (transposed Linear(1, E)) -> [E, 1]: same values.
    tensors.insert("t_embed_nn.lin1.weight".into(), (vec![t1v.len(), 1], t1v));

    let shape = |name: &str| -> Result<Vec<usize>, ModelError> {
        tensors
            .get(name)
            .map(|(s, _)| s.clone())
            .ok_or_else(|| ModelError::MissingWeight(format!("{PREFIX}{name}")))
    };
    let x1 = shape("x_embed_nn.0.weight")?;
    let f1 = shape("fc1.0.model.0.weight")?;
    let f4 = shape("fc4.0.weight")?;
    if x1.len() != 2 || f1.len() != 2 || f4.len() != 2 {
        return Err(err(path, "weights are not matrices"));
    }
    let count = |op: &str| g.node.iter().filter(|n| n.op_type == op).count();
    let calls = count("Erf") / 3;
    let random_normals = count("RandomNormalLike");
    let input_width = g
        .input
        .first()
        .and_then(|i| i.type_.as_ref())
        .and_then(|t| t.tensor_type().shape.as_ref())
        .and_then(|s| s.dim.get(1))
        .map(|d| d.dim_value() as usize)
        .unwrap_or(0);
    if input_width != 2 * x1[1] {
        return Err(err(
            path,
            format!("input width {input_width}, the observation embedding implies {}", 2 * x1[1]),
        ));
    }
    let steps = random_normals;
    if steps < 2 || calls < steps || schedule_constants.len() != 3 * steps - 1 {
        return Err(err(
            path,
            format!(
                "unexpected sampler: {calls} calls, {random_normals} noise draws, {} coefficients",
                schedule_constants.len()
            ),
        ));
    }
    // beta_T and beta_2 from their square roots (the third and the third-last constants),
    // then beta_1 = b1 from the linear schedule.
    let round3 = |b: f64| {
        if !(b.is_finite() && b > 0.0) {
            return b; // refused by the config's check
        }
        // The constants are f32: keep 3 significant digits (0.02, 1e-4).
        let k = 2 - b.abs().log10().floor() as i32;
        if k >= 0 {
            (b * 10f64.powi(k)).round() / 10f64.powi(k)
        } else {
            (b / 10f64.powi(-k)).round() * 10f64.powi(-k)
        }
    };
    let sq = |v: f32| (v as f64) * (v as f64);
    let b2 = sq(schedule_constants[2]);
    let beta_2 = sq(schedule_constants[schedule_constants.len() - 3]);
    let b1 = if steps > 2 { (beta_2 * (steps - 1) as f64 - b2) / (steps - 2) as f64 } else { beta_2 };
    let config = ModelConfig {
        hidden: f1[0],
        embed: x1[0],
        obs_dim: x1[1],
        action_dim: f4[0],
        steps,
        extra_steps: calls - steps,
        beta1: round3(b1),
        beta2: round3(b2),
        ..ModelConfig::default()
    };
    let model = Model::from_tensors(&config, &tensors)?;
    Ok(OnnxImport {
        model,
        calls,
        random_normals,
        schedule_constants,
        weight_uses,
        time1_source,
        input_width,
        nodes: g.node.len(),
    })
}
