//! Parameter naming and layout.
//!
//! Tensor names follow the PyTorch `state_dict` of the released model (`Model_mlp_diff_embed`,
//! without the DDPM wrapper's `nn_model.` prefix), so a checkpoint converts by renaming nothing.
//! Every matrix is row-major `[out, in]` as in `torch.nn.Linear`.

use crate::ModelConfig;

/// One tensor of the model file.
#[derive(Clone, Debug, PartialEq)]
pub struct TensorSpec {
    /// Name in the safetensors file.
    pub name: String,
    /// Shape.
    pub shape: Vec<usize>,
    /// Whether it is learned by gradient descent (BatchNorm running statistics and
    /// normalisation statistics are not).
    pub trainable: bool,
}

impl TensorSpec {
    /// Number of elements.
    pub fn numel(&self) -> usize {
        self.shape.iter().product()
    }
}

/// Names of the tensors of one linear layer.
pub fn linear_names(prefix: &str) -> (String, String) {
    (format!("{prefix}.weight"), format!("{prefix}.bias"))
}

/// Prefixes of the layers, in forward order.
pub mod names {
    /// Observation embedding, first linear (18 -> E).
    pub const OBS1: &str = "x_embed_nn.0";
    /// Observation embedding, second linear (E -> E).
    pub const OBS2: &str = "x_embed_nn.2";
    /// Action embedding, first linear (A -> E).
    pub const ACT1: &str = "y_embed_nn.0";
    /// Action embedding, second linear (E -> E).
    pub const ACT2: &str = "y_embed_nn.2";
    /// Time embedding, first linear (1 -> E, no bias), followed by sin.
    pub const TIME1: &str = "t_embed_nn.lin1";
    /// Time embedding, second linear (E -> E).
    pub const TIME2: &str = "t_embed_nn.lin2";
    /// fc1..fc3 linear layers.
    pub const FC_LINEAR: [&str; 3] = ["fc1.0.model.0", "fc2.0.model.0", "fc3.0.model.0"];
    /// fc1..fc3 BatchNorm layers.
    pub const FC_NORM: [&str; 3] = ["fc1.0.model.1", "fc2.0.model.1", "fc3.0.model.1"];
    /// The output layer.
    pub const FC4: &str = "fc4.0";
    /// Normalisation statistics (only with `normalise: true`).
    pub const NORM: [&str; 4] = ["norm.obs_mean", "norm.obs_std", "norm.action_mean", "norm.action_std"];
}

/// Every tensor the config implies, in a fixed order.
pub fn tensor_specs(c: &ModelConfig) -> Vec<TensorSpec> {
    let (e, n, a, o) = (c.embed, c.hidden, c.action_dim, c.obs_dim);
    let mut v = Vec::new();
    let mut lin = |prefix: &str, out: usize, inp: usize, bias: bool| {
        let (w, b) = linear_names(prefix);
        v.push(TensorSpec { name: w, shape: vec![out, inp], trainable: true });
        if bias {
            v.push(TensorSpec { name: b, shape: vec![out], trainable: true });
        }
    };
    lin(names::OBS1, e, o, true);
    lin(names::OBS2, e, e, true);
    lin(names::ACT1, e, a, true);
    lin(names::ACT2, e, e, true);
    lin(names::TIME1, e, 1, false);
    lin(names::TIME2, e, e, true);
    lin(names::FC_LINEAR[0], n, 4 * e, true);
    lin(names::FC_LINEAR[1], n, c.skip_width(), true);
    lin(names::FC_LINEAR[2], n, c.skip_width(), true);
    lin(names::FC4, a, c.skip_width(), true);
    for bn in names::FC_NORM {
        v.push(TensorSpec { name: format!("{bn}.weight"), shape: vec![n], trainable: true });
        v.push(TensorSpec { name: format!("{bn}.bias"), shape: vec![n], trainable: true });
        v.push(TensorSpec { name: format!("{bn}.running_mean"), shape: vec![n], trainable: false });
        v.push(TensorSpec { name: format!("{bn}.running_var"), shape: vec![n], trainable: false });
    }
    if c.normalise {
        for (i, name) in names::NORM.iter().enumerate() {
            let len = if i < 2 { c.input_width() } else { a };
            v.push(TensorSpec { name: (*name).to_string(), shape: vec![len], trainable: false });
        }
    }
    v
}
