//! The wrist F/T sensor as the driver models it: the contact wrench on the peg (TCP frame, about
//! the TCP) averaged over a tick's substeps, an optional low-pass, seeded bias drift and noise.

use super::MujocoDriver;
use super::config::PERIOD_S;
use mujoco_rs::prelude::MjtObjBase;
use nalgebra::{Matrix3, Vector3};
use rand::RngExt;
use std::f64::consts::PI;
use tacdiff_core::spatial::Wrench;

impl MujocoDriver {
    /// Adds the wrench the contacts apply to the peg (TCP frame, about the TCP) to `acc`.
    pub(super) fn accumulate_contact_wrench(&self, acc: &mut Wrench) {
        let d = &self.data;
        let ncon = d.ffi().ncon.max(0) as usize;
        if ncon == 0 {
            return;
        }
        // The sensor sits on the arm: the wrench in the nominal TCP frame (the peg's, unless it
        // has turned in the fingers), about the TCP (on the peg's axis either way).
        let p = d.xpos()[self.tcp_body];
        let m = d.xmat()[self.tcp_body];
        let tcp = Vector3::new(p[0], p[1], p[2]);
        // xmat is row-major: R[r][c] = m[3r + c]; columns are the TCP axes in the base frame.
        let r = Matrix3::new(m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8]);
        let (lo, hi) = self.peg_geoms;
        for (i, c) in d.contact().iter().enumerate().take(ncon) {
            let peg1 = (lo..=hi).contains(&c.geom1);
            let peg2 = (lo..=hi).contains(&c.geom2);
            if peg1 == peg2 || c.efc_address < 0 {
                continue;
            }
            let fc = d.contact_force(i);
            let fr = &c.frame;
            // Force in the base frame: contact-frame components along the frame's rows.
            let mut f = Vector3::new(
                fc[0] * fr[0] + fc[1] * fr[3] + fc[2] * fr[6],
                fc[0] * fr[1] + fc[1] * fr[4] + fc[2] * fr[7],
                fc[0] * fr[2] + fc[1] * fr[5] + fc[2] * fr[8],
            );
            let mut t = Vector3::new(
                fc[3] * fr[0] + fc[4] * fr[3] + fc[5] * fr[6],
                fc[3] * fr[1] + fc[4] * fr[4] + fc[5] * fr[7],
                fc[3] * fr[2] + fc[4] * fr[5] + fc[5] * fr[8],
            );
            // mj_contactForce gives the force on geom2; the peg as geom1 gets the opposite.
            if peg1 {
                f = -f;
                t = -t;
            }
            let arm = Vector3::new(c.pos[0], c.pos[1], c.pos[2]) - tcp;
            let tau = arm.cross(&f) + t;
            let fl = r.transpose() * f;
            let tl = r.transpose() * tau;
            acc[0] += fl.x;
            acc[1] += fl.y;
            acc[2] += fl.z;
            acc[3] += tl.x;
            acc[4] += tl.y;
            acc[5] += tl.z;
        }
    }

    /// The F/T reading of the next `read` from the tick's mean contact wrench `raw`: the optional
    /// first-order low-pass, then the bias random walk and white noise, drawn once per tick.
    pub(super) fn sense(&mut self, raw: Wrench) {
        if self.config.ft_lowpass_hz > 0.0 {
            let a = 1.0 - (-2.0 * PI * self.config.ft_lowpass_hz * PERIOD_S).exp();
            self.wrench += (raw - self.wrench) * a;
        } else {
            self.wrench = raw;
        }

        let c = &self.config;
        let (nf, nt, df, dt) =
            (c.ft_noise_force_n, c.ft_noise_torque_nm, c.ft_drift_force, c.ft_drift_torque);
        if nf > 0.0 || nt > 0.0 || df > 0.0 || dt > 0.0 {
            let sq = PERIOD_S.sqrt();
            for k in 0..6 {
                let (n, d) = if k < 3 { (nf, df) } else { (nt, dt) };
                let a = self.gauss();
                let b = self.gauss();
                self.ft_bias[k] += d * sq * a;
                self.ft_noise[k] = n * b;
            }
        }
    }

    fn gauss(&mut self) -> f64 {
        // Box-Muller; 1 - u keeps the log finite.
        let u1 = 1.0 - self.rng.random::<f64>();
        let u2 = self.rng.random::<f64>();
        (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
    }

    /// The current contacts: (geom1 name, geom2 name, position (base frame), distance) (tools and
    /// tests; allocates).
    pub fn contacts(&self) -> Vec<(String, String, [f64; 3], f64)> {
        let m = self.data.model();
        let name = |g: i32| m.id_to_name(MjtObjBase::mjOBJ_GEOM, g as usize).unwrap_or("?").to_string();
        let n = self.data.ffi().ncon.max(0) as usize;
        self.data.contact().iter().take(n).map(|c| (name(c.geom1), name(c.geom2), c.pos, c.dist)).collect()
    }
}
