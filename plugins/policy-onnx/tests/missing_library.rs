//! Without a loadable ONNX Runtime library the backend reports a clear error (no panic). Its
//! own test binary, so that no other test has loaded the library into the process.

use std::path::PathBuf;
use tacdiff_diffusion_model::{Model, ModelConfig};
use tacdiff_policy_onnx::{OnnxEngineError, OnnxError, OnnxOptions, OnnxPolicy};

#[test]
fn absent_or_invalid_library_is_a_clear_error() {
    let model = Model::random(&ModelConfig::df(1).expect("df1"), 1).expect("model");
    let absent = OnnxOptions {
        library: Some(PathBuf::from("/nonexistent/libonnxruntime.so.1.31.1")),
        ..OnnxOptions::default()
    };
    match OnnxPolicy::from_model(&model, &absent) {
        Err(e @ OnnxError::Engine(OnnxEngineError::Library(_))) => {
            eprintln!("absent: {e}");
            assert!(e.to_string().contains("not found"));
        }
        Err(e) => panic!("unexpected error {e}"),
        Ok(_) => panic!("a policy without a library"),
    }
    // A file that is not a shared library: dlopen fails inside ort.
    let bogus = OnnxOptions {
        library: Some(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("Cargo.toml")),
        ..OnnxOptions::default()
    };
    match OnnxPolicy::from_model(&model, &bogus) {
        Err(e @ OnnxError::Engine(OnnxEngineError::Library(_))) => eprintln!("not a library: {e}"),
        Err(e) => panic!("unexpected error {e}"),
        Ok(_) => panic!("a policy from Cargo.toml"),
    }
}
