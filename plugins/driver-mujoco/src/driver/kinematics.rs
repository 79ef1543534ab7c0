//! The arm's kinematics and dynamics from MuJoCo: inverse kinematics for a trial's start pose, the
//! TCP Jacobian, and g(q) from the bodies' COM Jacobians (the driver adds it, like the Franka).

use super::{MujocoDriver, setup};
use crate::panda;
use mujoco_rs::mujoco_c::{mj_jac, mj_jacBodyCom};
use nalgebra::{Matrix6, SMatrix, Vector3};
use tacdiff_core::driver::DriverError;
use tacdiff_core::spatial::{JOINTS, Jacobian, JointMatrix, JointVector, Pose, pose_error};

impl MujocoDriver {
    /// Solves the joint configuration putting the TCP at `target` (base frame) by damped least
    /// squares, starting from `q0` with a null-space pull towards it. Not for the 1 kHz path.
    pub fn solve_ik(&mut self, target: &Pose, q0: &[f64; JOINTS]) -> Result<JointVector, DriverError> {
        let q_ready = JointVector::from_column_slice(q0);
        let mut q = q_ready;
        for _ in 0..500 {
            self.data.qpos_mut()[..JOINTS].copy_from_slice(q.as_slice());
            self.data.forward_kinematics();
            let pose = self.tcp_pose();
            let e = pose_error(target, &pose);
            if e.fixed_rows::<3>(0).norm() < 1e-9 && e.fixed_rows::<3>(3).norm() < 1e-8 {
                self.stage1_done = false;
                self.gravity_fresh = false;
                return Ok(q);
            }
            // Damped and pulled towards q0 while far; plain Gauss-Newton close to the target.
            let far = e.norm() > 1e-4;
            let lambda2 = if far { 1e-4 } else { 1e-12 };
            let j = self.tcp_jacobian();
            let jjt = j * j.transpose() + Matrix6::identity() * lambda2;
            let Some(inv) = jjt.try_inverse() else {
                break;
            };
            let jpinv: SMatrix<f64, JOINTS, 6> = j.transpose() * inv;
            let step = jpinv * e;
            let null = if far {
                (JointMatrix::identity() - jpinv * j) * (q_ready - q) * 0.1
            } else {
                JointVector::zeros()
            };
            let mut dq = step + null;
            let n = dq.norm();
            if n > 0.2 {
                dq *= 0.2 / n;
            }
            q += dq;
            for i in 0..JOINTS {
                q[i] = q[i].clamp(panda::Q_MIN[i] + 1e-3, panda::Q_MAX[i] - 1e-3);
            }
        }
        self.stage1_done = false;
        Err(setup(format!(
            "no joint configuration puts the TCP at {:?} (inverse kinematics did not converge); is the hole within the arm's reach?",
            target.translation.vector.as_slice()
        )))
    }

    /// Base-frame Jacobian of the TCP at the current kinematics (allocation-free).
    pub(super) fn tcp_jacobian(&mut self) -> Jacobian {
        let p = self.data.xpos()[self.tcp_body];
        // SAFETY: the buffers hold 3 * MAX_DOF >= 3 * nv values (nv checked in new); the body id is valid.
        unsafe {
            mj_jac(
                self.data.model().ffi(),
                self.data.ffi(),
                self.jacp.as_mut_ptr(),
                self.jacr.as_mut_ptr(),
                &p,
                self.tcp_body as i32,
            );
        }
        let nv = self.nv;
        let mut j = Jacobian::zeros();
        for r in 0..3 {
            for c in 0..JOINTS {
                j[(r, c)] = self.jacp[r * nv + c];
                j[(r + 3, c)] = self.jacr[r * nv + c];
            }
        }
        j
    }

    /// g(q) from the bodies' COM Jacobians (needs the position stage done).
    fn compute_gravity(&mut self) -> JointVector {
        let mut g = JointVector::zeros();
        for &b in &self.dyn_bodies {
            // SAFETY: jacp holds 3 * nv values; b < nbody; a null jacr is allowed by MuJoCo.
            unsafe {
                mj_jacBodyCom(
                    self.data.model().ffi(),
                    self.data.ffi(),
                    self.jacp.as_mut_ptr(),
                    std::ptr::null_mut(),
                    b as i32,
                );
            }
            let m = self.data.model().body_mass()[b];
            let f = -m * self.gravity_vec;
            let nv = self.nv;
            for c in 0..JOINTS {
                g[c] += self.jacp[c] * f.x + self.jacp[nv + c] * f.y + self.jacp[2 * nv + c] * f.z;
            }
        }
        g
    }

    pub(super) fn ensure_stage1(&mut self) {
        if !self.stage1_done {
            self.data.step1();
            self.stage1_done = true;
            self.gravity = self.compute_gravity();
            self.gravity_fresh = true;
        }
    }

    /// Potential energy of the arm in gravity [J] (for finite-difference checks of g(q)); needs
    /// the kinematics of the current state (call `read` first).
    pub fn potential_energy(&self) -> f64 {
        let m = self.data.model().body_mass();
        let x = self.data.xipos();
        self.dyn_bodies
            .iter()
            .map(|&b| -m[b] * self.gravity_vec.dot(&Vector3::new(x[b][0], x[b][1], x[b][2])))
            .sum()
    }
}
