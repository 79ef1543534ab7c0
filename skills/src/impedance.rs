//! The impedance parameter group that several primitives share: stiffness K, damping ratio zeta
//! and the damping floors, declared once here. A primitive that starts from other values takes
//! the constant with `with_default` (and `with_doc` where K means something specific to it), so
//! the name, unit and bounds stay the same everywhere and one reader serves all.

use tacdiff_core::params::{Param, ParamSpec, Params};

/// Cartesian stiffness K (x, y, z, rx, ry, rz).
pub const STIFFNESS: Param<[f64; 6]> = Param::vector(
    "stiffness",
    "N/m, Nm/rad",
    &[500.0, 500.0, 500.0, 100.0, 100.0, 100.0],
    0.0,
    1e5,
    "Cartesian stiffness K",
);
/// Damping ratio zeta of D = 2 zeta sqrt(K).
pub const DAMPING_RATIO: Param<f64> =
    Param::scalar("damping_ratio", "1", 1.0, 0.0, 5.0, "damping D = 2 zeta sqrt(K)");
/// Translational damping floor where K is (near) zero.
pub const MIN_DAMPING: Param<f64> = Param::scalar(
    "min_damping",
    "N s/m",
    0.0,
    0.0,
    1e4,
    "translational damping floor where K is (near) zero",
);
/// Rotational damping floor where K is (near) zero.
pub const MIN_ROT_DAMPING: Param<f64> = Param::scalar(
    "min_rot_damping",
    "Nm s/rad",
    0.0,
    0.0,
    1e3,
    "rotational damping floor where K is (near) zero",
);

/// The group's core: K and zeta.
pub const SPECS: &[ParamSpec] = &[STIFFNESS.spec(), DAMPING_RATIO.spec()];
/// The damping floors.
pub const FLOOR_SPECS: &[ParamSpec] = &[MIN_DAMPING.spec(), MIN_ROT_DAMPING.spec()];

/// K and zeta as read from a primitive's parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Impedance {
    /// Stiffness K [N/m x3, Nm/rad x3].
    pub stiffness: [f64; 6],
    /// Damping ratio zeta [1].
    pub damping_ratio: f64,
}

impl Impedance {
    /// Reads [`STIFFNESS`] and [`DAMPING_RATIO`].
    pub fn read(p: &Params) -> Self {
        Self { stiffness: p.get(STIFFNESS), damping_ratio: p.get(DAMPING_RATIO) }
    }
}

/// The damping floors as read from a primitive's parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DampingFloor {
    /// Translational floor [N s/m].
    pub translational: f64,
    /// Rotational floor [Nm s/rad].
    pub rotational: f64,
}

impl DampingFloor {
    /// Reads [`MIN_DAMPING`] and [`MIN_ROT_DAMPING`].
    pub fn read(p: &Params) -> Self {
        Self { translational: p.get(MIN_DAMPING), rotational: p.get(MIN_ROT_DAMPING) }
    }
}
