//! The reported model terms (J, J_body, g, M, C dq) against finite differences of the
//! kinematics, the potential energy, the mass matrix and the simulated dynamics.
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use tacdiff_core::driver::RobotDriver;
use tacdiff_core::robot::{RobotModel, RobotState};
use tacdiff_core::spatial::{JointMatrix, JointVector, pose_error};
use tacdiff_driver_mujoco::{MujocoDriver, panda};

fn read_at(d: &mut MujocoDriver, q: &JointVector, dq: &JointVector) -> (RobotState, RobotModel) {
    d.set_joint_state(q, dq);
    let mut s = RobotState::default();
    let mut m = RobotModel::default();
    d.read(&mut s, &mut m).unwrap();
    (s, m)
}

fn configs() -> Vec<JointVector> {
    let ready = JointVector::from_column_slice(&panda::Q_READY);
    let mut other = ready;
    other += JointVector::from_column_slice(&[0.3, 0.2, -0.4, 0.3, 0.5, -0.3, 0.6]);
    vec![ready, other]
}

#[test]
fn jacobians_match_finite_differences_of_the_tcp_pose() {
    let mut d = driver_at("cuboid", &in_hole(0.0, 0.0, -0.05));
    for q0 in configs() {
        let (s0, m0) = read_at(&mut d, &q0, &JointVector::zeros());
        let h = 1e-6;
        let mut worst: f64 = 0.0;
        let mut worst_body: f64 = 0.0;
        let rt = s0.pose.rotation.to_rotation_matrix().into_inner().transpose();
        for i in 0..7 {
            let mut qp = q0;
            qp[i] += h;
            let mut qm = q0;
            qm[i] -= h;
            let (sp, _) = read_at(&mut d, &qp, &JointVector::zeros());
            let (sm, _) = read_at(&mut d, &qm, &JointVector::zeros());
            let col = pose_error(&sp.pose, &sm.pose) / (2.0 * h);
            for r in 0..6 {
                worst = worst.max((col[r] - m0.jacobian[(r, i)]).abs());
            }
            let lin = rt * col.fixed_rows::<3>(0);
            let ang = rt * col.fixed_rows::<3>(3);
            for r in 0..3 {
                worst_body = worst_body.max((lin[r] - m0.body_jacobian[(r, i)]).abs());
                worst_body = worst_body.max((ang[r] - m0.body_jacobian[(r + 3, i)]).abs());
            }
        }
        println!("J vs FD: max abs error {worst:.2e}; J_body: {worst_body:.2e}");
        assert!(worst < 1e-7, "J error {worst}");
        assert!(worst_body < 1e-7, "J_body error {worst_body}");
        // The twist is J dq.
        let dq = JointVector::from_column_slice(&[0.1, -0.2, 0.3, 0.1, -0.1, 0.2, 0.3]);
        let (s, m) = read_at(&mut d, &q0, &dq);
        assert!((s.twist - m.jacobian * dq).norm() < 1e-12);
    }
}

#[test]
fn gravity_is_the_gradient_of_the_potential_energy() {
    let mut d = driver_at("cuboid", &in_hole(0.0, 0.0, -0.05));
    for q0 in configs() {
        let (_, m0) = read_at(&mut d, &q0, &JointVector::zeros());
        let h = 1e-6;
        let mut worst: f64 = 0.0;
        for i in 0..7 {
            let mut qp = q0;
            qp[i] += h;
            let mut qm = q0;
            qm[i] -= h;
            read_at(&mut d, &qp, &JointVector::zeros());
            let vp = d.potential_energy();
            read_at(&mut d, &qm, &JointVector::zeros());
            let vm = d.potential_energy();
            let gi = (vp - vm) / (2.0 * h);
            worst = worst.max((gi - m0.gravity[i]).abs());
        }
        println!("g = {:.4?}; max abs error vs dV/dq {worst:.2e} Nm", m0.gravity.as_slice());
        assert!(worst < 1e-6, "g error {worst}");
    }
}

/// C(q, dq) dq from the Lagrangian: dM/dt dq - 1/2 d/dq (dq^T M dq), both by central differences.
#[test]
fn coriolis_matches_the_lagrangian_of_the_mass_matrix() {
    let mut d = driver_at("cuboid", &in_hole(0.0, 0.0, -0.05));
    let dq = JointVector::from_column_slice(&[0.6, -0.5, 0.7, 0.4, -0.8, 0.9, 1.1]);
    for q0 in configs() {
        let (_, m0) = read_at(&mut d, &q0, &dq);
        let h = 1e-6;
        let mass = |d: &mut MujocoDriver, q: &JointVector| -> JointMatrix {
            read_at(d, q, &JointVector::zeros()).1.mass
        };
        let mdot = (mass(&mut d, &(q0 + dq * h)) - mass(&mut d, &(q0 - dq * h))) / (2.0 * h);
        let mut grad = JointVector::zeros();
        for i in 0..7 {
            let mut qp = q0;
            qp[i] += h;
            let mut qm = q0;
            qm[i] -= h;
            let ep = (dq.transpose() * mass(&mut d, &qp) * dq)[0];
            let em = (dq.transpose() * mass(&mut d, &qm) * dq)[0];
            grad[i] = (ep - em) / (2.0 * h);
        }
        let c = mdot * dq - 0.5 * grad;
        let err = (c - m0.coriolis).abs().max();
        println!(
            "C dq = {:.4?}; Lagrangian FD {:.4?}; max abs error {err:.2e} Nm",
            m0.coriolis.as_slice(),
            c.as_slice()
        );
        assert!(err < 1e-5, "C dq error {err}");
        // M is symmetric positive definite.
        assert!((m0.mass - m0.mass.transpose()).abs().max() < 1e-12);
        assert!(m0.mass.cholesky().is_some());
    }
}

/// Simulated dynamics: from rest, a small torque on top of the driver's gravity compensation
/// accelerates the arm by M^-1 tau; with no torque it stays still (g(q) is exact).
#[test]
fn mass_matrix_and_gravity_match_the_simulated_dynamics() {
    for q0 in configs() {
        // Zero torque: the driver's own g(q) holds the arm.
        let mut d = driver_at("cuboid", &in_hole(0.0, 0.0, -0.05));
        let mut s = RobotState::default();
        let mut m = RobotModel::default();
        d.set_joint_state(&q0, &JointVector::zeros());
        d.read(&mut s, &mut m).unwrap();
        d.write(&JointVector::zeros()).unwrap();
        d.read(&mut s, &mut m).unwrap();
        let drift = (m.mass * s.dq / 0.001).abs().max();
        println!("zero command: residual generalized force {drift:.2e} Nm");
        assert!(drift < 1e-3, "arm drifts under gravity compensation: {drift}");

        // A small torque: M dq_dot = tau (damping and Coriolis are second order from rest).
        let tau = JointVector::from_column_slice(&[0.5, -0.4, 0.3, 0.5, 0.2, -0.3, 0.25]);
        d.set_joint_state(&q0, &JointVector::zeros());
        d.read(&mut s, &mut m).unwrap();
        let m_start = m.mass;
        d.write(&tau).unwrap();
        d.read(&mut s, &mut m).unwrap();
        let implied = m_start * s.dq / 0.001;
        let rel = (implied - tau).norm() / tau.norm();
        println!(
            "M dq/dt = {:.4?} for tau = {:.4?}: relative error {:.3} %",
            implied.as_slice(),
            tau.as_slice(),
            rel * 100.0
        );
        assert!(rel < 0.02, "M inconsistent with the simulated dynamics: {rel}");
    }
}
