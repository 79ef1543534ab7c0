//! Writes the seed inputs of every target (and the template dataset the `dataset` target copies)
//! from the repository's real files, a tiny generated model and a tiny recorded dataset. Run by
//! hand before fuzzing (see README.md); the replay test does not need it.
//!
//! `cargo test -p tacdiff-fuzz --test seeds -- --ignored`
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use tacdiff_core::task::{Override, load_task};
use tacdiff_diffusion_model::{Model, ModelConfig, Schedule, export};
use tacdiff_fuzz::{DATASET_FILES, PRIM_RHAI, dataset_input, join2};

/// A graph shaped like the authors' released sampler graphs, as `onnx::import` reads them, for a
/// tiny network: every weight an initializer `nn_model.<name>`, the time embedding's first layer
/// a `[1, E]` `onnx::MatMul_*` initializer read by the MatMul before each `Sin`, three `Erf` per
/// call, one `RandomNormalLike` per step and 3T - 1 scalar `onnx::Mul_*` coefficients.
fn released_like(m: &Model) -> Vec<u8> {
    use onnx_protobuf::tensor_shape_proto::Dimension;
    use onnx_protobuf::{
        GraphProto, ModelProto, NodeProto, TensorProto, TensorShapeProto, TypeProto, ValueInfoProto,
    };
    use protobuf::{Message, MessageField};
    let c = &m.config;
    let tensor = |name: &str, dims: &[usize], data: Vec<f32>| TensorProto {
        name: name.into(),
        dims: dims.iter().map(|d| *d as i64).collect(),
        data_type: 1,
        float_data: data,
        ..Default::default()
    };
    let node = |op: &str, inputs: &[&str], output: &str| NodeProto {
        op_type: op.into(),
        input: inputs.iter().map(|s| s.to_string()).collect(),
        output: vec![output.into()],
        ..Default::default()
    };
    let mut g = GraphProto { name: "released-like".into(), ..Default::default() };
    let by_name: std::collections::BTreeMap<String, (Vec<usize>, &[f32])> =
        m.tensors().into_iter().map(|(n, s, d)| (n, (s, d))).collect();
    for spec in tacdiff_diffusion_model::layout::tensor_specs(c) {
        let (shape, data) = &by_name[&spec.name];
        if spec.name == "t_embed_nn.lin1.weight" {
            g.initializer.push(tensor("onnx::MatMul_1", &[1, c.embed], data.to_vec()));
        } else {
            g.initializer.push(tensor(&format!("nn_model.{}", spec.name), shape, data.to_vec()));
        }
    }
    let sched = Schedule::new(c);
    let mut consts = Vec::new();
    for i in (1..=c.steps).rev() {
        let k = sched.coefficients(i);
        consts.push(k.a);
        consts.push(k.b);
        if i > 1 {
            consts.push(k.s);
        }
    }
    for (j, v) in consts.iter().enumerate() {
        g.initializer.push(tensor(&format!("onnx::Mul_{}", 100 + j), &[], vec![*v]));
    }
    g.node.push(node("Identity", &["onnx::MatMul_1"], "tw"));
    for call in 0..c.calls() {
        let mm = format!("mm{call}");
        g.node.push(node("MatMul", &["t", "tw"], &mm));
        g.node.push(node("Sin", &[&mm], &format!("sin{call}")));
        g.node.push(node(
            "Gemm",
            &["x", "nn_model.x_embed_nn.0.weight", "nn_model.x_embed_nn.0.bias"],
            &format!("xe{call}"),
        ));
        for e in 0..3 {
            g.node.push(node("Erf", &[&format!("sin{call}")], &format!("erf{call}_{e}")));
        }
    }
    for s in 0..c.steps {
        g.node.push(node("RandomNormalLike", &["y"], &format!("z{s}")));
    }
    let mut dims = Vec::new();
    for d in [1, c.input_width() as i64] {
        let mut dim = Dimension::new();
        dim.set_dim_value(d);
        dims.push(dim);
    }
    let shape = TensorShapeProto { dim: dims, ..Default::default() };
    let tt = onnx_protobuf::type_proto::Tensor {
        elem_type: 1,
        shape: MessageField::some(shape),
        ..Default::default()
    };
    let mut tp = TypeProto::new();
    tp.set_tensor_type(tt);
    g.input.push(ValueInfoProto { name: "x".into(), type_: MessageField::some(tp), ..Default::default() });
    let model = ModelProto { ir_version: 6, graph: MessageField::some(g), ..Default::default() };
    model.write_to_bytes().unwrap()
}

fn here() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn repo() -> PathBuf {
    here().join("../..")
}

fn put(target: &str, name: &str, bytes: &[u8]) {
    let dir = here().join("corpus").join(target);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join(format!("seed-{name}")), bytes).unwrap();
}

fn files(dir: &Path, ext: &str, prefix: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.extension().is_some_and(|e| e == ext)
                && p.file_name().is_some_and(|n| n.to_string_lossy().starts_with(prefix))
        })
        .collect();
    v.sort();
    v
}

fn seed_files(target: &str, paths: &[PathBuf]) {
    for p in paths {
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        put(target, &name, &std::fs::read(p).unwrap());
    }
}

fn tiny(hidden: usize, normalise: bool) -> Model {
    let c = ModelConfig {
        hidden,
        embed: 4,
        steps: 3,
        extra_steps: 1,
        normalise,
        ..ModelConfig::with_hidden(hidden)
    };
    Model::random(&c, 7).unwrap()
}

/// Edits of a released-like graph that made `onnx::import` panic (overflow checks on): a zero
/// schedule coefficient (`round3` of 0), initializer dims whose product overflows i64, and
/// negative dims (cast to huge widths).
fn onnx_regressions(released: &[u8]) {
    use onnx_protobuf::ModelProto;
    use protobuf::Message;
    let edit = |name: &str, f: &dyn Fn(&mut onnx_protobuf::GraphProto)| {
        let mut m = ModelProto::parse_from_bytes(released).unwrap();
        f(m.graph.as_mut().unwrap());
        let bytes = m.write_to_bytes().unwrap();
        assert!(tacdiff_fuzz::onnx_model(&bytes).is_err(), "{name}");
        let dir = here().join("corpus/onnx_model");
        std::fs::write(dir.join(format!("crash-{name}.onnx")), bytes).unwrap();
    };
    edit("round3-zero-coefficient", &|g| {
        let t = g.initializer.iter_mut().find(|t| t.name == "onnx::Mul_102").unwrap();
        t.float_data = vec![0.0];
    });
    edit("dims-product-overflow", &|g| {
        let t = g.initializer.iter_mut().find(|t| t.name == "nn_model.x_embed_nn.0.weight").unwrap();
        t.dims = vec![1 << 32, 1 << 32];
    });
    edit("negative-dims", &|g| {
        let t = g.initializer.iter_mut().find(|t| t.name == "nn_model.x_embed_nn.0.weight").unwrap();
        t.dims = vec![-1, -1];
        t.float_data = vec![0.5];
    });
}

#[test]
#[ignore = "writes the seed corpora; run by hand"]
fn write_seeds() {
    let r = repo();
    let bad = r.join("tests/bad-input");
    seed_files("task_yaml", &files(&r.join("trees/tasks"), "yaml", ""));
    seed_files("task_yaml", &files(&bad, "yaml", "task-"));
    seed_files("tree_yaml", &files(&r.join("trees"), "yaml", ""));
    seed_files("tree_yaml", &files(&bad, "yaml", "tree-"));
    seed_files("tree_yaml", &files(&bad, "yaml", "ok-"));
    seed_files("object_yaml", &files(&r.join("trees/objects"), "yaml", ""));
    seed_files("rhai_script", &files(&bad, "rhai", ""));
    put("rhai_script", "prim.rhai", PRIM_RHAI.as_bytes());
    for (i, c) in [
        "depth() > 0.028",
        "f_ext(2) < -5.0 && time() > 1.0",
        "2 * push_n",
        "twist(5).abs() < 0.1 || hole_pos(2) > 0.0",
    ]
    .iter()
    .enumerate()
    {
        put("rhai_script", &format!("condition-{i}"), c.as_bytes());
    }

    // Models: config beside, config in the metadata only, normalised.
    for (name, m) in [("h4", tiny(4, false)), ("h8-norm", tiny(8, true))] {
        let st = m.to_safetensors_bytes().unwrap();
        put("model_safetensors", &format!("{name}-json"), &join2(m.config.to_json().as_bytes(), &st));
        put("model_safetensors", &format!("{name}-meta"), &join2(b"", &st));
        let step = export::to_bytes(&export::step_graph(&m).unwrap()).unwrap();
        put("onnx_model", &format!("{name}-step.onnx"), &step);
        let sampler =
            export::to_bytes(&export::sampler_graph(&m, &Schedule::new(&m.config)).unwrap()).unwrap();
        let released = released_like(&m);
        tacdiff_fuzz::onnx_model(&released).unwrap();
        put("onnx_model", &format!("{name}-released-like.onnx"), &released);
        if name == "h4" {
            onnx_regressions(&released);
        }
        if sampler.len() < 256 * 1024 {
            put("onnx_model", &format!("{name}-sampler.onnx"), &sampler);
        }
    }

    // A config asking for the largest network it allows (hidden 65536, 17 GB of weights) beside a
    // weight file that holds nothing: refused as missing weights, before anything is allocated.
    let empty_st: Vec<u8> = [&2u64.to_le_bytes()[..], b"{}"].concat();
    let huge = join2(ModelConfig::with_hidden(65536).to_json().as_bytes(), &empty_st);
    assert!(tacdiff_fuzz::model_safetensors(&huge).is_err());
    std::fs::write(here().join("corpus/model_safetensors/regression-huge-hidden"), huge).unwrap();

    // A tiny dataset: two short point-mass expert episodes.
    let mut reg = tacdiff_fuzz::registry();
    let over = [Override::parse("time_limit_s=0.02").unwrap()];
    let task = load_task(&r.join("trees/tasks/point-mass-expert.yaml"), &over, &mut reg).unwrap();
    let out = std::env::temp_dir().join(format!("tacdiff-fuzz-seed-dataset-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let opts = tacdiff_recorder::CollectOptions { episodes: 2, jobs: 1, ..Default::default() };
    tacdiff_recorder::collect(&task, tacdiff_fuzz::registry, &out, &opts, &mut |_| ControlFlow::Continue(()))
        .unwrap();
    for (i, (rel, _)) in DATASET_FILES.iter().enumerate() {
        let bytes = std::fs::read(out.join(rel)).unwrap();
        let dst = here().join("data/dataset").join(rel);
        std::fs::create_dir_all(dst.parent().unwrap()).unwrap();
        std::fs::write(&dst, &bytes).unwrap();
        put("dataset", &format!("file-{i}"), &dataset_input(i, &bytes));
    }
    let _ = std::fs::remove_dir_all(&out);
}
