//! The plugin surface: factory, object files, seeded trials, limits, sensor noise, scene export.
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use nalgebra::Translation3;
use std::path::PathBuf;
use tacdiff_core::driver::{DriverContext, DriverFactory, RobotDriver};
use tacdiff_core::params::{ParamValue, Params};
use tacdiff_core::robot::{RobotModel, RobotState};
use tacdiff_core::spatial::JointVector;
use tacdiff_driver_mujoco::testkit::{Impedance, impedance_torque};
use tacdiff_driver_mujoco::{MujocoDriverFactory, ObjectSpec, export_scene};

fn context(name: &str) -> DriverContext {
    DriverContext {
        object_file: Some(objects_dir().join(format!("{name}.yaml"))),
        hole: nominal_hole(),
        seed: 7,
    }
}

fn params(pairs: &[(&str, f64)]) -> Params {
    let f = MujocoDriverFactory;
    let mut p = Params::defaults(f.params());
    for (k, v) in pairs {
        p.set(k, ParamValue::Scalar(*v));
    }
    p
}

#[test]
fn the_five_objects_load() {
    for name in OBJECTS {
        let o = object(name);
        assert!(o.success_depth_m <= o.hole_depth_m);
        println!(
            "{name}: peg {:.1} g, min width {:.2} mm, clearance {:.3} mm",
            o.peg_mass() * 1e3,
            o.min_width() * 1e3,
            o.clearance_m * 1e3
        );
    }
}

#[test]
fn factory_builds_a_driver_with_the_documented_info() {
    let f = MujocoDriverFactory;
    assert_eq!(f.name(), "mujoco");
    let d = f.create(&Params::defaults(f.params()), &context("cuboid")).unwrap();
    let i = d.info();
    assert_eq!(i.name, "mujoco");
    assert_eq!(i.period_s, 0.001);
    assert_eq!(i.torque_limit.as_slice(), &[87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]);
    assert_eq!(i.torque_rate_limit, 1000.0);
    assert!(i.adds_gravity && i.simulated);
    // No object anywhere: a clear parameter error.
    let ctx = DriverContext { object_file: None, ..context("cuboid") };
    let e = f.create(&Params::defaults(f.params()), &ctx).err().unwrap();
    assert!(e.to_string().contains("object"), "{e}");
}

/// One trial of 400 ticks with the default perturbation and sensor noise on: a trace of joint
/// positions and wrench readings.
fn trace(seed: u64) -> (Vec<f64>, nalgebra::Isometry3<f64>) {
    let f = MujocoDriverFactory;
    let p = params(&[
        ("ft_noise_force_n", 0.2),
        ("ft_drift_force_n_per_sqrt_s", 0.5),
        ("start_offset_xy_m", 0.001),
    ]);
    let mut d = f.create(&p, &context("cuboid")).unwrap();
    let setup = d.start_trial(seed).unwrap();
    let hole = setup.true_hole.unwrap();
    let mut s = RobotState::default();
    let mut m = RobotModel::default();
    d.read(&mut s, &mut m).unwrap();
    let mut imp =
        Impedance::new(nominal_hole() * Translation3::new(0.0, 0.0, 0.01), s.q).with_axis_stiffness(0.0);
    imp.feed_forward_tcp[2] = 8.0;
    let mut out = Vec::new();
    for _ in 0..400 {
        d.read(&mut s, &mut m).unwrap();
        out.extend_from_slice(s.q.as_slice());
        out.extend_from_slice(s.external_wrench.as_slice());
        out.extend_from_slice(s.tau_measured.as_slice());
        let tau = impedance_torque(&imp, &s, &m);
        d.write(&tau).unwrap();
    }
    (out, hole)
}

#[test]
fn same_seed_gives_the_same_trial_bit_for_bit() {
    let (a, ha) = trace(42);
    let (b, hb) = trace(42);
    let (c, hc) = trace(43);
    assert_eq!(ha, hb);
    assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()), "same seed, different traces");
    assert_ne!(ha, hc);
    assert_ne!(a, c);
    // The perturbation stays within its bounds (2 mm, 2 deg) of the nominal hole.
    for h in [ha, hc] {
        let rel = nominal_hole().inverse() * h;
        assert!(
            rel.translation.x.abs() <= 0.002 && rel.translation.y.abs() <= 0.002 && rel.translation.z == 0.0
        );
        assert!(rel.rotation.angle() <= 2f64.to_radians() + 1e-12);
    }
    // The start pose: 20 mm above the nominal entry (+- 1 mm start offset), pointing into it.
    let f = MujocoDriverFactory;
    let mut d = f.create(&params(&[]), &context("cyl-s")).unwrap();
    d.start_trial(5).unwrap();
    let mut s = RobotState::default();
    let mut m = RobotModel::default();
    d.read(&mut s, &mut m).unwrap();
    let rel = nominal_hole().inverse() * s.pose;
    assert!(
        (rel.translation.z + 0.02).abs() < 1e-8
            && rel.translation.x.abs() < 1e-8
            && rel.rotation.angle() < 1e-7
    );
}

#[test]
fn torque_and_rate_limits_are_enforced() {
    let mut d = driver_at("cuboid", &in_hole(0.0, 0.0, -0.05));
    let mut s = RobotState::default();
    let mut m = RobotModel::default();
    d.read(&mut s, &mut m).unwrap();
    let g = m.gravity;
    let huge = JointVector::from_element(500.0);
    d.write(&huge).unwrap();
    d.read(&mut s, &mut m).unwrap();
    // First tick from a zero command: at most 1000 Nm/s * 1 ms = 1 Nm above gravity.
    assert!(((s.tau_measured - g) - JointVector::from_element(1.0)).abs().max() < 1e-9);
    for _ in 0..200 {
        d.read(&mut s, &mut m).unwrap();
        d.write(&huge).unwrap();
    }
    d.read(&mut s, &mut m).unwrap();
    for i in 0..7 {
        assert!(s.tau_measured[i].abs() <= [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0][i] + 1e-9);
    }
    assert!(d.write(&JointVector::from_element(f64::NAN)).is_err());
}

#[test]
fn sensor_noise_and_drift_are_seeded_and_sized() {
    let f = MujocoDriverFactory;
    let p = params(&[("ft_noise_force_n", 0.5), ("ft_noise_torque_nm", 0.02)]);
    let mut d = f.create(&p, &context("cuboid")).unwrap();
    d.start_trial(3).unwrap();
    let mut s = RobotState::default();
    let mut m = RobotModel::default();
    let mut fz = Vec::new();
    let mut tx = Vec::new();
    for _ in 0..2000 {
        d.read(&mut s, &mut m).unwrap();
        fz.push(s.external_wrench[2]);
        tx.push(s.external_wrench[3]);
        let tau = m.coriolis; // hold: gravity is added by the driver
        d.write(&tau).unwrap();
    }
    let std = |v: &[f64]| {
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
    };
    let (sf, st) = (std(&fz[1..]), std(&tx[1..]));
    println!("free-space F/T noise: std fz {sf:.3} N (0.5 set), tx {st:.4} Nm (0.02 set)");
    assert!((sf - 0.5).abs() < 0.05 && (st - 0.02).abs() < 0.002);
    // Off by default.
    let mut d = f.create(&params(&[]), &context("cuboid")).unwrap();
    d.start_trial(3).unwrap();
    for _ in 0..50 {
        d.read(&mut s, &mut m).unwrap();
        d.write(&m.coriolis.clone()).unwrap();
    }
    d.read(&mut s, &mut m).unwrap();
    assert_eq!(s.external_wrench.norm(), 0.0);
}

fn bad(text: &str) -> String {
    ObjectSpec::from_yaml(text, "bad.yaml").err().unwrap().to_string()
}

const GOOD: &str = "name: t\nprofile:\n  kind: box\n  size_x_m: 0.03\n  size_y_m: 0.02\nlength_m: 0.05\nclearance_m: 0.0001\nhole_depth_m: 0.02\nsuccess_depth_m: 0.015\n";

#[test]
fn bad_object_files_are_rejected_with_file_field_and_place() {
    assert!(ObjectSpec::from_yaml(GOOD, "good.yaml").is_ok());
    let cases = [
        (GOOD.replace("clearance_m: 0.0001", "clearance_m: -0.0001"), "clearance_m", "bad.yaml:7:1"),
        (GOOD.replace("clearance_m: 0.0001", "clearance_m: 0.05"), "clearance_m", "smallest width"),
        (GOOD.replace("kind: box", "kind: sphere"), "unknown variant `sphere`", "bad.yaml:3"),
        (GOOD.replace("hole_depth_m: 0.02\n", ""), "missing field `hole_depth_m`", "bad.yaml"),
        (GOOD.replace("length_m: 0.05", "length_m: long"), "length_m", "bad.yaml:6"),
        (GOOD.replace("size_x_m: 0.03", "size_x_m: 0.0"), "profile.size_x_m", "bad.yaml:4:3"),
        (format!("{GOOD}colour: red\n"), "unknown field `colour`", "bad.yaml:10"),
        (GOOD.replace("success_depth_m: 0.015", "success_depth_m: 0.5"), "success_depth_m", "bad.yaml:9:1"),
        (
            GOOD.replace("hole_depth_m: 0.02", "hole_depth_m: 0.049"),
            "hole_depth_m",
            "deeper than the peg reaches",
        ),
        ("name: [unclosed".to_string(), "bad.yaml", "bad.yaml:1"),
    ];
    for (text, want1, want2) in cases {
        let e = bad(&text);
        println!("{e}");
        assert!(e.contains(want1) && e.contains(want2), "error {e:?} should mention {want1:?} and {want2:?}");
    }
    // A missing file names the path.
    let e = ObjectSpec::from_file(&PathBuf::from("/nonexistent/obj.yaml")).err().unwrap().to_string();
    assert!(e.contains("/nonexistent/obj.yaml"), "{e}");
    // And the factory reports it as a parameter error, no panic.
    let f = MujocoDriverFactory;
    let ctx =
        DriverContext { object_file: Some(PathBuf::from("/nonexistent/obj.yaml")), ..context("cuboid") };
    assert!(f.create(&Params::defaults(f.params()), &ctx).is_err());
}

/// The exported MJCF loads in MuJoCo's own Python bindings (skipped, with a reason, when the
/// project-local venv of .ci/setup-mujoco.sh is absent).
#[test]
fn exported_scene_loads_in_mujoco_python() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let python = root.join(".runtime/mujoco/venv/bin/python");
    let dir = std::env::temp_dir().join(format!("tacdiff-mujoco-export-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for name in OBJECTS {
        let xml =
            export_scene(&objects_dir().join(format!("{name}.yaml")), &nominal_hole(), &params(&[])).unwrap();
        assert!(xml.contains("<keyframe>"));
        let path = dir.join(format!("{name}.xml"));
        std::fs::write(&path, &xml).unwrap();
        if !python.exists() {
            println!(
                "skipped the Python load check: {} not found (run .ci/setup-mujoco.sh)",
                python.display()
            );
            continue;
        }
        let out = std::process::Command::new(&python)
            .arg("-c")
            .arg("import sys, mujoco; m = mujoco.MjModel.from_xml_path(sys.argv[1]); d = mujoco.MjData(m); mujoco.mj_resetDataKeyframe(m, d, 0); mujoco.mj_forward(m, d); print(m.nbody, m.ngeom, m.nv, d.ncon)")
            .arg(&path)
            .output()
            .unwrap();
        assert!(out.status.success(), "{name}: {}", String::from_utf8_lossy(&out.stderr));
        println!(
            "{name}: python mujoco loaded it: nbody ngeom nv ncon = {}",
            String::from_utf8_lossy(&out.stdout).trim()
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// Start and end pictures of a trial are written as PNG.
#[test]
fn snapshots_are_written() {
    let dir = std::env::temp_dir().join(format!("tacdiff-mujoco-snap-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for name in ["cuboid", "key", "prism"] {
        let obj = object(name);
        let mut d = driver_at(name, &in_hole(0.0005, 0.0, -0.002));
        let start = dir.join(format!("{name}-start.png"));
        tacdiff_driver_mujoco::snapshot_png(&d, &start, "start").unwrap();
        let hole = *d.true_hole();
        let mut imp =
            Impedance::new(hole * Translation3::new(0.0, 0.0, obj.hole_depth_m), Default::default())
                .with_axis_stiffness(0.0);
        run(&mut d, &mut imp, 300, |k, _, s, imp| {
            if k == 0 {
                imp.q_rest = s.q;
                imp.feed_forward_tcp[2] = 10.0;
            }
        });
        let end = dir.join(format!("{name}-end.png"));
        tacdiff_driver_mujoco::snapshot_png(&d, &end, "end").unwrap();
        for p in [start, end] {
            let bytes = std::fs::read(&p).unwrap();
            assert!(bytes.len() > 1000 && bytes[1..4] == *b"PNG", "{}", p.display());
        }
    }
    println!("pictures in {}", dir.display());
}

/// The optional F/T low-pass smooths the impulsive wall contacts of a sliding peg and keeps the
/// mean.
#[test]
fn ft_lowpass_smooths_and_keeps_the_mean() {
    let mut stats = Vec::new();
    for hz in [0.0, 30.0] {
        let obj = object("cuboid");
        let hole = nominal_hole();
        let cfg = tacdiff_driver_mujoco::DriverConfig {
            ft_lowpass_hz: hz,
            ..tacdiff_driver_mujoco::DriverConfig::unperturbed()
        };
        let mut d = tacdiff_driver_mujoco::MujocoDriver::new(obj.clone(), hole, cfg).unwrap();
        let q = d
            .solve_ik(&(hole * Translation3::new(0.0, 0.0, 0.001)), &tacdiff_driver_mujoco::panda::Q_READY)
            .unwrap();
        d.start_at(&hole, &q, 0).unwrap();
        let mut imp =
            Impedance::new(hole * Translation3::new(0.0, 0.0, obj.hole_depth_m), Default::default())
                .with_axis_stiffness(0.0);
        let mut fx = Vec::new();
        run(&mut d, &mut imp, 1000, |k, _, s, imp| {
            if k == 0 {
                imp.q_rest = s.q;
                imp.feed_forward_tcp[0] = 5.0;
                imp.feed_forward_tcp[2] = 10.0;
            }
            if (150..300).contains(&k) {
                fx.push(s.external_wrench[0]);
            }
        });
        let mean = fx.iter().sum::<f64>() / fx.len() as f64;
        let std = (fx.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / fx.len() as f64).sqrt();
        println!("low-pass {hz} Hz: fx mean {mean:.3} N, std {std:.3} N while sliding (ticks 150..300)");
        stats.push((mean, std));
    }
    assert!(stats[1].1 < 0.5 * stats[0].1, "{stats:?}");
    assert!((stats[1].0 - stats[0].0).abs() < 0.2 * stats[0].0.abs().max(1.0));
}
