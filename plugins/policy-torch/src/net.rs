//! The noise estimator as a libtorch module. Variable names are those of the released PyTorch
//! `state_dict` (the `layout` of tacdiff-diffusion-model), so weights move between this module,
//! the safetensors file and the other backends by name alone.

use tacdiff_diffusion_model::ModelConfig;
use tacdiff_diffusion_model::layout::names;
use tch::nn::{self, Module, ModuleT};
use tch::{Kind, Tensor};

/// The estimator eps_theta(x, y, t): x the 36 inputs, y the noisy action, t = i / T.
#[derive(Debug)]
pub struct TorchNet {
    obs1: nn::Linear,
    obs2: nn::Linear,
    act1: nn::Linear,
    act2: nn::Linear,
    time1: nn::Linear,
    time2: nn::Linear,
    fc: [nn::Linear; 3],
    bn: [nn::BatchNorm; 3],
    fc4: nn::Linear,
    obs_dim: i64,
    leaky_slope: f64,
    residual_div: f64,
}

fn path<'a>(root: &nn::Path<'a>, prefix: &str) -> nn::Path<'a> {
    prefix.split('.').fold(root.clone(), |p, part| p / part)
}

impl TorchNet {
    /// Creates the variables under `root` with PyTorch's default initialisation.
    pub fn new(root: &nn::Path<'_>, c: &ModelConfig) -> Self {
        let (e, n, a, o) = (c.embed as i64, c.hidden as i64, c.action_dim as i64, c.obs_dim as i64);
        let lin =
            |prefix: &str, inp: i64, out: i64| nn::linear(path(root, prefix), inp, out, Default::default());
        let skip = n + a + 1;
        let bn_cfg = nn::BatchNormConfig { eps: c.bn_eps, ..Default::default() };
        let bn = |k: usize| nn::batch_norm1d(path(root, names::FC_NORM[k]), n, bn_cfg);
        Self {
            obs1: lin(names::OBS1, o, e),
            obs2: lin(names::OBS2, e, e),
            act1: lin(names::ACT1, a, e),
            act2: lin(names::ACT2, e, e),
            time1: nn::linear(
                path(root, names::TIME1),
                1,
                e,
                nn::LinearConfig { bias: false, ..Default::default() },
            ),
            time2: lin(names::TIME2, e, e),
            fc: [
                lin(names::FC_LINEAR[0], 4 * e, n),
                lin(names::FC_LINEAR[1], skip, n),
                lin(names::FC_LINEAR[2], skip, n),
            ],
            bn: [bn(0), bn(1), bn(2)],
            fc4: lin(names::FC4, skip, a),
            obs_dim: o,
            leaky_slope: c.leaky_slope,
            residual_div: c.residual_div,
        }
    }

    fn leaky(&self, x: &Tensor) -> Tensor {
        // max(x, s x) is LeakyReLU for 0 < s < 1, with the slope the config names.
        x.maximum(&(x * self.leaky_slope))
    }

    fn embed_obs(&self, o: &Tensor) -> Tensor {
        // The released code multiplies the observation embeddings by -1 (an always-zero mask).
        -self.obs2.forward(&self.leaky(&self.obs1.forward(o)))
    }

    /// eps for a batch: `x` [B, 36], `y` [B, 6], `t` [B, 1] (= i / T). `train` selects
    /// BatchNorm's batch statistics (and updates the running ones).
    pub fn forward(&self, x: &Tensor, y: &Tensor, t: &Tensor, train: bool) -> Tensor {
        let xe = self.embed_obs(&x.narrow(1, 0, self.obs_dim));
        let xpe = self.embed_obs(&x.narrow(1, self.obs_dim, self.obs_dim));
        let ye = self.act2.forward(&self.leaky(&self.act1.forward(y)));
        let te = self.time2.forward(&self.time1.forward(t).sin());
        let block =
            |k: usize, input: &Tensor| self.bn[k].forward_t(&self.fc[k].forward(input), train).gelu("none");
        let h1 = block(0, &Tensor::cat(&[xe, xpe, ye, te], 1));
        let in2 = Tensor::cat(&[&h1 / self.residual_div, y.shallow_clone(), t.shallow_clone()], 1);
        let h2 = block(1, &in2) + &h1 / self.residual_div;
        let in3 = Tensor::cat(&[&h2 / self.residual_div, y.shallow_clone(), t.shallow_clone()], 1);
        let h3 = block(2, &in3) + &h2 / self.residual_div;
        self.fc4.forward(&Tensor::cat(&[h3, y.shallow_clone(), t.shallow_clone()], 1))
    }
}

/// A [B, W] f32 tensor from row-major data.
pub fn matrix(data: &[f32], width: usize) -> Tensor {
    Tensor::from_slice(data).reshape([(data.len() / width.max(1)) as i64, width as i64]).to_kind(Kind::Float)
}
