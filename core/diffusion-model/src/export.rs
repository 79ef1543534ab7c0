//! Writes ONNX graphs of a model with the `onnx-protobuf` types (feature `onnx`).
//!
//! - [`step_graph`] / [`export_step`]: one call of the noise estimator. Inputs `obs` [1, 36]
//!   (already normalised when the model normalises), `y` [1, A], `t` [1, 1] (= i / T); output
//!   `eps` [1, A].
//! - [`sampler_graph`] / [`export_sampler`]: the whole sampler, T + extra calls unrolled, with
//!   the noise as an input so that runs are reproducible. Inputs `input` [1, 36] (raw units) and
//!   `noise` [1, noise_len] (layout of [`crate::noise`]: the initial y, then one z per call with
//!   i > 1); output `output` [1, A] (raw units).
//!
//! Both graphs use opset 17 (IR version 8) and only standard operators: linear layers as
//! `Gemm` with `transB = 1` on the PyTorch `[out, in]` weights, LeakyRelu, Sin,
//! BatchNormalization in inference form (running statistics), exact GELU built from Erf,
//! Concat, Reshape, Split, Neg and elementwise arithmetic. Every weight is stored once and read
//! by every unrolled call; the schedule coefficients are f32 scalars from [`Schedule`], applied
//! in the reference sampler's order `a * (y - eps * b) + s * z`.

use crate::layout::{linear_names, names};
use crate::{Linear, Model, ModelError, Schedule};
use onnx_protobuf::attribute_proto::AttributeType;
use onnx_protobuf::tensor_shape_proto::Dimension;
use onnx_protobuf::type_proto;
use onnx_protobuf::{
    AttributeProto, GraphProto, ModelProto, NodeProto, OperatorSetIdProto, TensorProto, TensorShapeProto,
    TypeProto, ValueInfoProto,
};
use protobuf::{EnumOrUnknown, Message, MessageField};
use std::collections::HashSet;
use std::path::Path;

/// The opset the graphs declare.
pub const OPSET: i64 = 17;
/// The ONNX IR version the graphs declare (8 goes with opset 17).
pub const IR_VERSION: i64 = 8;

const FLOAT: i32 = 1;
const INT64: i32 = 7;

/// A graph under construction.
struct Builder {
    graph: GraphProto,
    inits: HashSet<String>,
    next: usize,
}

fn attr_int(name: &str, v: i64) -> AttributeProto {
    AttributeProto {
        name: name.into(),
        type_: EnumOrUnknown::new(AttributeType::INT),
        i: v,
        ..Default::default()
    }
}

fn attr_float(name: &str, v: f32) -> AttributeProto {
    AttributeProto {
        name: name.into(),
        type_: EnumOrUnknown::new(AttributeType::FLOAT),
        f: v,
        ..Default::default()
    }
}

fn value_info(name: &str, dims: &[i64]) -> ValueInfoProto {
    let shape = TensorShapeProto {
        dim: dims
            .iter()
            .map(|d| {
                let mut dim = Dimension::new();
                dim.set_dim_value(*d);
                dim
            })
            .collect(),
        ..Default::default()
    };
    let tensor =
        type_proto::Tensor { elem_type: FLOAT, shape: MessageField::some(shape), ..Default::default() };
    let mut tp = TypeProto::new();
    tp.set_tensor_type(tensor);
    ValueInfoProto { name: name.into(), type_: MessageField::some(tp), ..Default::default() }
}

impl Builder {
    fn new(name: &str) -> Self {
        Self { graph: GraphProto { name: name.into(), ..Default::default() }, inits: HashSet::new(), next: 0 }
    }

    fn input(&mut self, name: &str, dims: &[i64]) -> String {
        self.graph.input.push(value_info(name, dims));
        name.to_string()
    }

    fn output(&mut self, name: &str, dims: &[i64]) {
        self.graph.output.push(value_info(name, dims));
    }

    /// A float initializer (added once per name).
    fn floats(&mut self, name: &str, dims: &[i64], data: &[f32]) -> String {
        if self.inits.insert(name.to_string()) {
            let raw: Vec<u8> = data.iter().flat_map(|v| v.to_le_bytes()).collect();
            self.graph.initializer.push(TensorProto {
                name: name.into(),
                dims: dims.to_vec(),
                data_type: FLOAT,
                raw_data: raw,
                ..Default::default()
            });
        }
        name.to_string()
    }

    /// A scalar float constant, named by its bits so equal values share one initializer.
    fn scalar(&mut self, v: f32) -> String {
        let name = format!("const_f32_{:08x}", v.to_bits());
        self.floats(&name, &[], &[v])
    }

    fn int64s(&mut self, name: &str, data: &[i64]) -> String {
        if self.inits.insert(name.to_string()) {
            let raw: Vec<u8> = data.iter().flat_map(|v| v.to_le_bytes()).collect();
            self.graph.initializer.push(TensorProto {
                name: name.into(),
                dims: vec![data.len() as i64],
                data_type: INT64,
                raw_data: raw,
                ..Default::default()
            });
        }
        name.to_string()
    }

    fn fresh(&mut self, hint: &str) -> String {
        self.next += 1;
        format!("{hint}_{}", self.next)
    }

    /// Adds a node with one output; returns the output's name.
    fn node(&mut self, op: &str, inputs: &[&str], attrs: Vec<AttributeProto>) -> String {
        let out = self.fresh(&op.to_ascii_lowercase());
        self.node_into(op, inputs, vec![out.clone()], attrs);
        out
    }

    fn node_into(&mut self, op: &str, inputs: &[&str], outputs: Vec<String>, attrs: Vec<AttributeProto>) {
        let name = format!("n{}_{op}", self.graph.node.len());
        self.graph.node.push(NodeProto {
            name,
            op_type: op.into(),
            input: inputs.iter().map(|s| s.to_string()).collect(),
            output: outputs,
            attribute: attrs,
            ..Default::default()
        });
    }

    /// `x W^T + b` with the PyTorch weight of layer `prefix`.
    fn linear(&mut self, prefix: &str, l: &Linear, x: &str) -> String {
        let (wn, bn) = linear_names(prefix);
        let w = self.floats(&wn, &[l.out as i64, l.inp as i64], &l.weight);
        let mut inputs = vec![x.to_string(), w];
        if l.has_bias {
            inputs.push(self.floats(&bn, &[l.out as i64], &l.bias));
        }
        let refs: Vec<&str> = inputs.iter().map(|s| s.as_str()).collect();
        self.node("Gemm", &refs, vec![attr_int("transB", 1)])
    }

    fn binary(&mut self, op: &str, a: &str, b: &str) -> String {
        self.node(op, &[a, b], Vec::new())
    }

    /// Exact GELU in the reference's order: `(x * 0.5) * (1 + erf(x * (1 / sqrt 2)))`.
    fn gelu(&mut self, x: &str) -> String {
        let half = self.scalar(0.5);
        let inv = self.scalar(std::f32::consts::FRAC_1_SQRT_2);
        let one = self.scalar(1.0);
        let xh = self.binary("Mul", x, &half);
        let xs = self.binary("Mul", x, &inv);
        let e = self.node("Erf", &[&xs], Vec::new());
        let e1 = self.binary("Add", &e, &one);
        self.binary("Mul", &xh, &e1)
    }

    fn concat(&mut self, parts: &[&str]) -> String {
        self.node("Concat", parts, vec![attr_int("axis", 1)])
    }

    fn finish(self, doc: &str) -> ModelProto {
        ModelProto {
            ir_version: IR_VERSION,
            opset_import: vec![OperatorSetIdProto {
                domain: String::new(),
                version: OPSET,
                ..Default::default()
            }],
            producer_name: "tacdiff".into(),
            producer_version: env!("CARGO_PKG_VERSION").into(),
            doc_string: doc.into(),
            graph: MessageField::some(self.graph),
            ..Default::default()
        }
    }
}

/// The network's pieces that do not depend on the call.
struct Net<'m> {
    m: &'m Model,
}

impl Net<'_> {
    /// `[-E_x(o), -E_x(o_prev)]` as one [1, 2E] tensor: the 36 inputs reshaped to [2, 18], one
    /// shared embedding, negated (the released code's context mask) and reshaped back.
    fn observation_embedding(&self, g: &mut Builder, x: &str) -> String {
        let c = &self.m.config;
        let s2 = g.int64s("shape_obs_rows", &[c.n_obs as i64, c.obs_dim as i64]);
        let rows = g.node("Reshape", &[x, &s2], Vec::new());
        let h = g.linear(names::OBS1, &self.m.obs1, &rows);
        let h = g.node("LeakyRelu", &[&h], vec![attr_float("alpha", c.leaky_slope as f32)]);
        let e = g.linear(names::OBS2, &self.m.obs2, &h);
        let e = g.node("Neg", &[&e], Vec::new());
        let s1 = g.int64s("shape_obs_flat", &[1, (c.n_obs * c.embed) as i64]);
        g.node("Reshape", &[&e, &s1], Vec::new())
    }

    fn block(&self, g: &mut Builder, k: usize, x: &str) -> String {
        let c = &self.m.config;
        let n = c.hidden as i64;
        let h = g.linear(names::FC_LINEAR[k], &self.m.fc[k], x);
        let bn = &self.m.bn[k];
        let p = names::FC_NORM[k];
        let gamma = g.floats(&format!("{p}.weight"), &[n], &bn.weight);
        let beta = g.floats(&format!("{p}.bias"), &[n], &bn.bias);
        let mean = g.floats(&format!("{p}.running_mean"), &[n], &bn.running_mean);
        let var = g.floats(&format!("{p}.running_var"), &[n], &bn.running_var);
        let z = g.node(
            "BatchNormalization",
            &[&h, &gamma, &beta, &mean, &var],
            vec![attr_float("epsilon", c.bn_eps as f32)],
        );
        g.gelu(&z)
    }

    /// One call of the estimator: `xe` from [`Self::observation_embedding`], `y` [1, A],
    /// `t` [1, 1]. Returns eps [1, A].
    fn estimator(&self, g: &mut Builder, xe: &str, y: &str, t: &str) -> String {
        let c = &self.m.config;
        let slope = c.leaky_slope as f32;
        let ya = g.linear(names::ACT1, &self.m.act1, y);
        let ya = g.node("LeakyRelu", &[&ya], vec![attr_float("alpha", slope)]);
        let ye = g.linear(names::ACT2, &self.m.act2, &ya);
        let tw = g.linear(names::TIME1, &self.m.time1, t);
        let ts = g.node("Sin", &[&tw], Vec::new());
        let te = g.linear(names::TIME2, &self.m.time2, &ts);
        let cat1 = g.concat(&[xe, &ye, &te]);
        let h1 = self.block(g, 0, &cat1);
        let div = g.scalar(c.residual_div as f32);
        let mut h = h1;
        for k in 1..3 {
            let hd = g.binary("Div", &h, &div);
            let cat = g.concat(&[&hd, y, t]);
            let b = self.block(g, k, &cat);
            h = g.binary("Add", &b, &hd);
        }
        let cat4 = g.concat(&[&h, y, t]);
        g.linear(names::FC4, &self.m.fc4, &cat4)
    }
}

fn check_model(m: &Model) -> Result<(), ModelError> {
    m.config.validate()?;
    if m.config.normalise != m.norm.is_some() {
        return Err(ModelError::Config(
            "normalise is set but the model has no statistics (or the reverse)".into(),
        ));
    }
    Ok(())
}

/// The graph of one call of the noise estimator (see the module docs).
pub fn step_graph(model: &Model) -> Result<ModelProto, ModelError> {
    check_model(model)?;
    let c = &model.config;
    let mut g = Builder::new("tacdiff_noise_estimator");
    let obs = g.input("obs", &[1, c.input_width() as i64]);
    let y = g.input("y", &[1, c.action_dim as i64]);
    let t = g.input("t", &[1, 1]);
    let net = Net { m: model };
    let xe = net.observation_embedding(&mut g, &obs);
    let eps = net.estimator(&mut g, &xe, &y, &t);
    g.node_into("Identity", &[&eps], vec!["eps".into()], Vec::new());
    g.output("eps", &[1, c.action_dim as i64]);
    Ok(g.finish("TacDiffusion noise estimator, one call: eps(obs, y, t = i / T)"))
}

/// The graph of the whole sampler with the noise as an input (see the module docs).
pub fn sampler_graph(model: &Model, schedule: &Schedule) -> Result<ModelProto, ModelError> {
    check_model(model)?;
    let c = &model.config;
    if schedule.steps != c.steps || schedule.alpha.len() != c.steps + 1 {
        return Err(ModelError::Config(format!(
            "the schedule has {} steps, the model {}",
            schedule.steps, c.steps
        )));
    }
    let a = c.action_dim;
    let a64 = a as i64;
    let noise_len = a * c.steps;
    let mut g = Builder::new("tacdiff_sampler");
    let input = g.input("input", &[1, c.input_width() as i64]);
    let noise = g.input("noise", &[1, noise_len as i64]);
    let net = Net { m: model };

    let x = match &model.norm {
        Some(n) => {
            let w = c.input_width() as i64;
            let mu = g.floats(names::NORM[0], &[1, w], &n.obs_mean);
            let sd = g.floats(names::NORM[1], &[1, w], &n.obs_std);
            let d = g.binary("Sub", &input, &mu);
            g.binary("Div", &d, &sd)
        }
        None => input.clone(),
    };
    let xe = net.observation_embedding(&mut g, &x);

    // noise -> the initial y and z_0..z_{T-2}, [1, A] each.
    let parts: Vec<String> = (0..c.steps).map(|k| format!("noise_part_{k}")).collect();
    let split = g.int64s("noise_split", &vec![a64; c.steps]);
    g.node_into("Split", &[&noise, &split], parts.clone(), vec![attr_int("axis", 1)]);

    let mut y = parts[0].clone();
    for call in 0..schedule.calls() {
        let i = schedule.index_of_call(call);
        let k = schedule.coefficients(i);
        let t = g.floats(&format!("t_{i}"), &[1, 1], &[k.t]);
        let eps = net.estimator(&mut g, &xe, &y, &t);
        let cb = g.scalar(k.b);
        let ca = g.scalar(k.a);
        let eb = g.binary("Mul", &eps, &cb);
        let d = g.binary("Sub", &y, &eb);
        let mut next = g.binary("Mul", &ca, &d);
        if let Some(off) = schedule.noise_offset(call, a) {
            let part = parts.get(off / a).ok_or_else(|| {
                ModelError::Config(format!("noise offset {off} outside the {noise_len} noise values"))
            })?;
            let cs = g.scalar(k.s);
            let sz = g.binary("Mul", &cs, part);
            next = g.binary("Add", &next, &sz);
        }
        y = next;
    }
    let out = match &model.norm {
        Some(n) => {
            let sd = g.floats(names::NORM[3], &[1, a64], &n.action_std);
            let mu = g.floats(names::NORM[2], &[1, a64], &n.action_mean);
            let s = g.binary("Mul", &y, &sd);
            g.binary("Add", &s, &mu)
        }
        None => y,
    };
    g.node_into("Identity", &[&out], vec!["output".into()], Vec::new());
    g.output("output", &[1, a64]);
    Ok(g.finish(&format!(
        "TacDiffusion sampler: {} calls ({} steps + {} at t = 1), noise input [1, {noise_len}]",
        schedule.calls(),
        c.steps,
        schedule.extra_steps
    )))
}

/// The graph type the builders return (`onnx_protobuf::ModelProto`).
pub type OnnxModel = ModelProto;

/// Serialises a graph to the ONNX file format.
pub fn to_bytes(proto: &ModelProto) -> Result<Vec<u8>, ModelError> {
    proto.write_to_bytes().map_err(|e| ModelError::Onnx {
        path: "<memory>".into(),
        reason: format!("cannot serialise the graph: {e}"),
    })
}

fn write(proto: &ModelProto, path: &Path) -> Result<(), ModelError> {
    let bytes = to_bytes(proto)?;
    std::fs::write(path, bytes).map_err(|e| ModelError::Io { path: path.display().to_string(), source: e })
}

/// Writes the one-call noise estimator to `path`.
pub fn export_step(model: &Model, path: &Path) -> Result<(), ModelError> {
    write(&step_graph(model)?, path)
}

/// Writes the whole sampler (noise as an input) to `path`.
pub fn export_sampler(model: &Model, schedule: &Schedule, path: &Path) -> Result<(), ModelError> {
    write(&sampler_graph(model, schedule)?, path)
}
