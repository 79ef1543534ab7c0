//! The model rearranged for fast sampling. Everything that does not depend on the noisy action
//! is computed ahead:
//!
//! - BatchNorm (eval) is folded into fc1..fc3: `W' = s W`, `b' = s (b - mean) + beta`,
//!   `s = gamma / sqrt(var + eps)`; the residual divisor 1.414 into fc2/fc3's h columns; the -1
//!   of the observation embeddings into fc1's observation columns.
//! - fc1's observation part is one product per action (`c1`); its time part, the time
//!   embedding itself, and fc2..fc4's t column are tabulated per schedule index (`tb*`).
//! - The action embedding's second linear is folded into fc1 (`Wc = s W1_y W_y2`, computed in
//!   f64): per step fc1 costs N x 128 multiply-adds instead of N x 512 and the 128 x 128 layer
//!   disappears.

use crate::kernels::{Packed, Precision};
use tacdiff_diffusion_model::{Model, Schedule, StepCoefficients};

pub(crate) struct Prepared {
    pub a: usize,
    pub e: usize,
    pub n_pad: usize,
    pub e_pad: usize,
    pub obs_dim: usize,
    pub obs_pad: usize,
    pub slope: f32,
    pub inv_div: f32,
    pub calls: Vec<StepCoefficients>,
    /// Noise offset per call (None: z = 0).
    pub noise_off: Vec<Option<usize>>,
    pub noise_len: usize,
    pub obs1: Packed,
    pub obs1_b: Vec<f32>,
    pub obs2: Packed,
    pub obs2_b: Vec<f32>,
    /// fc1's observation columns, BN-scaled and negated: N x 2E (always f32).
    pub w1x: Packed,
    /// Action embedding layer 1, transposed `[A][E]`, and its bias.
    pub act1_t: Vec<f32>,
    pub act1_b: Vec<f32>,
    /// fc1's action part folded with the action embedding's second layer: N x E.
    pub wc: Packed,
    /// Per schedule index i (0..=T, row 0 unused): fc1 bias incl. time embedding, `n_pad` each.
    pub tb1: Vec<f32>,
    /// fc2 and fc3: h columns (N x N), y columns transposed `[A][n_pad]`, per-index bias.
    pub w23: [Packed; 2],
    pub w23y: [Vec<f32>; 2],
    pub tb23: [Vec<f32>; 2],
    /// fc4: h rows `[A][n_pad]`, y part `[A][A]`, per-index bias `[T+1][A]`.
    pub w4: Vec<f32>,
    pub w4y: Vec<f32>,
    pub tb4: Vec<f32>,
    /// Normalisation (obs mean, obs std, action mean, action std), when configured.
    pub norm: Option<[Vec<f32>; 4]>,
}

impl Prepared {
    pub fn new(m: &Model, prec: Precision) -> Self {
        let c = &m.config;
        let (a, e, n, t_steps) = (c.action_dim, c.embed, c.hidden, c.steps);
        let n_pad = n.next_multiple_of(16);
        let e_pad = e.next_multiple_of(16);
        let schedule = Schedule::new(c);
        let calls = schedule.calls_coefficients();
        let noise_off = (0..calls.len()).map(|k| schedule.noise_offset(k, a)).collect();
        let eps = c.bn_eps;
        let div = c.residual_div;
        let scale = |k: usize| -> Vec<f64> {
            let bn = &m.bn[k];
            (0..n).map(|r| bn.weight[r] as f64 / (bn.running_var[r] as f64 + eps).sqrt()).collect()
        };
        let shift = |k: usize, s: &[f64], r: usize, extra: f64| -> f64 {
            let bn = &m.bn[k];
            s[r] * (m.fc[k].bias[r] as f64 + extra - bn.running_mean[r] as f64) + bn.bias[r] as f64
        };
        let t_of = |i: usize| (i as f64 / t_steps as f64) as f32;

        let obs_pad = c.obs_dim.next_multiple_of(2);
        let obs1 = Packed::new(e, c.obs_dim, obs_pad, Precision::F32, |r, j| m.obs1.row(r)[j]);
        let obs2 = Packed::new(e, e, e_pad, Precision::F32, |r, j| m.obs2.row(r)[j]);

        // fc1.
        let s1 = scale(0);
        let w1 = &m.fc[0];
        let w1x = Packed::new(n, 2 * e, 2 * e, Precision::F32, |r, j| (-s1[r] * w1.row(r)[j] as f64) as f32);
        let mut wc = vec![0.0f64; n * e];
        for r in 0..n {
            let row = &w1.row(r)[2 * e..3 * e];
            for (k, wk) in row.iter().enumerate() {
                let wk = *wk as f64;
                let y2 = m.act2.row(k);
                for (mm, v) in y2.iter().enumerate() {
                    wc[r * e + mm] += wk * *v as f64;
                }
            }
            for v in &mut wc[r * e..(r + 1) * e] {
                *v *= s1[r];
            }
        }
        let wc = Packed::new(n, e, e_pad, prec, |r, j| wc[r * e + j] as f32);
        let mut tb1 = vec![0.0f32; (t_steps + 1) * n_pad];
        for i in 1..=t_steps {
            let te = m.embed_time(t_of(i));
            for r in 0..n {
                let row = w1.row(r);
                let by2: f64 =
                    row[2 * e..3 * e].iter().zip(&m.act2.bias).map(|(w, b)| *w as f64 * *b as f64).sum();
                let tt: f64 = row[3 * e..4 * e].iter().zip(&te).map(|(w, v)| *w as f64 * *v as f64).sum();
                tb1[i * n_pad + r] = shift(0, &s1, r, by2 + tt) as f32;
            }
        }
        let mut act1_t = vec![0.0f32; a * e];
        for r in 0..e {
            for j in 0..a {
                act1_t[j * e + r] = m.act1.row(r)[j];
            }
        }

        // fc2, fc3.
        let mk = |k: usize| -> (Packed, Vec<f32>, Vec<f32>) {
            let s = scale(k);
            let w = &m.fc[k];
            let p = Packed::new(n, n, n_pad, prec, |r, j| (s[r] * w.row(r)[j] as f64 / div) as f32);
            let mut wy = vec![0.0f32; a * n_pad];
            for r in 0..n {
                for j in 0..a {
                    wy[j * n_pad + r] = (s[r] * w.row(r)[n + j] as f64) as f32;
                }
            }
            let mut tb = vec![0.0f32; (t_steps + 1) * n_pad];
            for i in 1..=t_steps {
                for r in 0..n {
                    let tcol = w.row(r)[n + a] as f64 * t_of(i) as f64;
                    tb[i * n_pad + r] = shift(k, &s, r, tcol) as f32;
                }
            }
            (p, wy, tb)
        };
        let (p2, y2, t2) = mk(1);
        let (p3, y3, t3) = mk(2);

        // fc4.
        let mut w4 = vec![0.0f32; a * n_pad];
        let mut w4y = vec![0.0f32; a * a];
        let mut tb4 = vec![0.0f32; (t_steps + 1) * a];
        for o in 0..a {
            let row = m.fc4.row(o);
            w4[o * n_pad..o * n_pad + n].copy_from_slice(&row[..n]);
            w4y[o * a..(o + 1) * a].copy_from_slice(&row[n..n + a]);
            for i in 1..=t_steps {
                tb4[i * a + o] = m.fc4.bias[o] + row[n + a] * t_of(i);
            }
        }
        let norm = m
            .norm
            .as_ref()
            .map(|z| [z.obs_mean.clone(), z.obs_std.clone(), z.action_mean.clone(), z.action_std.clone()]);
        Self {
            a,
            e,
            n_pad,
            e_pad,
            obs_dim: c.obs_dim,
            obs_pad,
            slope: c.leaky_slope as f32,
            inv_div: (1.0 / div) as f32,
            calls,
            noise_off,
            noise_len: c.noise_len(),
            obs1,
            obs1_b: m.obs1.bias.clone(),
            obs2,
            obs2_b: m.obs2.bias.clone(),
            w1x,
            act1_t,
            act1_b: m.act1.bias.clone(),
            wc,
            tb1,
            w23: [p2, p3],
            w23y: [y2, y3],
            tb23: [t2, t3],
            w4,
            w4y,
            tb4,
            norm,
        }
    }

    /// Bytes of weights read per denoising call (the per-step working set).
    pub fn step_bytes(&self) -> usize {
        self.wc.bytes()
            + self.w23[0].bytes()
            + self.w23[1].bytes()
            + (self.w4.len() + 2 * self.w23y[0].len()) * 4
    }

    pub fn panels(&self) -> usize {
        self.n_pad / 16
    }
}
