//! What is optimised: the primitive and the ranges of its parameters, and the unit cube the
//! optimiser searches, mapped linearly onto them.

use crate::ExperimentError;
use crate::tree_values::{round, target_params};
use tacdiff_core::params::Param;
use tacdiff_core::task::LoadedTask;

/// One optimised value: `param[indices]` of the primitive (several indices are tied together).
#[derive(Clone, Debug, PartialEq)]
pub struct Dimension {
    /// Parameter name of the primitive.
    pub param: String,
    /// Indices into a vector parameter that take the value (empty for a scalar).
    pub indices: Vec<usize>,
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
    /// Short label for reports.
    pub label: String,
}

impl Dimension {
    /// A scalar parameter of the primitive, by its declared constant.
    pub fn scalar(param: Param<f64>, lo: f64, hi: f64, label: &str) -> Self {
        Self { param: param.name().into(), indices: Vec::new(), lo, hi, label: label.into() }
    }

    /// Entries `indices` of a vector parameter (tied together), by its declared constant; an
    /// index beyond `N` is refused where the values are read ([`current_values`]).
    pub fn entries<const N: usize>(
        param: Param<[f64; N]>,
        indices: &[usize],
        lo: f64,
        hi: f64,
        label: &str,
    ) -> Self {
        Self { param: param.name().into(), indices: indices.to_vec(), lo, hi, label: label.into() }
    }
}

/// What is optimised.
#[derive(Clone, Debug, PartialEq)]
pub struct Space {
    /// The primitive whose first occurrence in the tree gets the values.
    pub primitive: String,
    /// The dimensions.
    pub dims: Vec<Dimension>,
}

impl Space {
    /// `label = value` for each dimension, for error messages.
    pub fn describe(&self, values: &[f64]) -> String {
        let parts: Vec<String> =
            self.dims.iter().zip(values).map(|(d, v)| format!("{} = {}", d.label, round(*v))).collect();
        format!("{{{}}}", parts.join(", "))
    }

    /// The reference's 18 parameters on the `expert_insert` primitive: 6 search amplitudes,
    /// 5 frequencies (x, y, z, rx, ry; rz keeps the tree's), 5 phases (y, z, rx, ry, rz,
    /// relative to x, which keeps the tree's), 2 stiffnesses (lateral x = y, rotational).
    pub fn expert18() -> Self {
        use tacdiff_skills::expert_insert::{
            NAME, SEARCH_AMPLITUDE as A, SEARCH_FREQUENCY as F, SEARCH_PHASE as P, SEARCH_STIFFNESS as K,
        };
        let tau = std::f64::consts::TAU;
        Self {
            primitive: NAME.into(),
            dims: vec![
                Dimension::entries(A, &[0], 0.0, 10.0, "a_fx"),
                Dimension::entries(A, &[1], 0.0, 10.0, "a_fy"),
                Dimension::entries(A, &[2], 0.0, 10.0, "a_fz"),
                Dimension::entries(A, &[3], 0.0, 1.0, "a_tx"),
                Dimension::entries(A, &[4], 0.0, 1.0, "a_ty"),
                Dimension::entries(A, &[5], 0.0, 1.0, "a_tz"),
                Dimension::entries(F, &[0], 0.0, 3.0, "f_x"),
                Dimension::entries(F, &[1], 0.0, 3.0, "f_y"),
                Dimension::entries(F, &[2], 0.0, 3.0, "f_z"),
                Dimension::entries(F, &[3], 0.0, 3.0, "f_rx"),
                Dimension::entries(F, &[4], 0.0, 3.0, "f_ry"),
                Dimension::entries(P, &[1], 0.0, tau, "phi_y"),
                Dimension::entries(P, &[2], 0.0, tau, "phi_z"),
                Dimension::entries(P, &[3], 0.0, tau, "phi_rx"),
                Dimension::entries(P, &[4], 0.0, tau, "phi_ry"),
                Dimension::entries(P, &[5], 0.0, tau, "phi_rz"),
                Dimension::entries(K, &[0, 1], 100.0, 3000.0, "k_lat"),
                Dimension::entries(K, &[3, 4, 5], 2.0, 200.0, "k_rot"),
            ],
        }
    }

    /// The shipped expert's parameters on the `corner_insert` primitive (cost is dominated by
    /// the fixed stage durations on success, by the forces and the tilt on failure): the four
    /// stage durations, the tilt and shift, the pushes and lateral forces, and the wiggle
    /// (yaw search) amplitude and frequency.
    pub fn corner12() -> Self {
        use tacdiff_skills::corner_insert as c;
        Self {
            primitive: c::NAME.into(),
            dims: vec![
                Dimension::scalar(c::TILT_TIME, 0.2, 1.2, "t_tilt"),
                Dimension::scalar(c::DROP_TIME, 0.05, 0.6, "t_drop"),
                Dimension::scalar(c::SLIDE_TIME, 0.3, 2.5, "t_slide"),
                Dimension::scalar(c::STAND_TIME, 0.3, 2.5, "t_stand"),
                Dimension::scalar(c::TILT, 0.05, 0.3, "tilt"),
                Dimension::scalar(c::OFFSET, 0.0, 0.006, "offset"),
                Dimension::scalar(c::PUSH, 2.0, 20.0, "push"),
                Dimension::scalar(c::SLIDE_PUSH, 1.0, 10.0, "slide_push"),
                Dimension::scalar(c::CORNER_FORCE, 1.0, 10.0, "f_corner"),
                Dimension::scalar(c::INSERT_CORNER_FORCE, 0.0, 5.0, "f_corner_in"),
                Dimension::scalar(c::YAW_TORQUE, 0.0, 0.3, "a_tz"),
                Dimension::scalar(c::YAW_FREQUENCY, 0.2, 4.0, "f_tz"),
            ],
        }
    }

    /// The space for a task's tree: [`Space::expert18`] when it has an `expert_insert` action,
    /// else [`Space::corner12`] when it has a `corner_insert` one (the shipped expert).
    pub fn for_task(task: &LoadedTask) -> Result<Self, ExperimentError> {
        for space in [Self::expert18(), Self::corner12()] {
            if target_params(task, &space.primitive).is_ok() {
                return Ok(space);
            }
        }
        Err(ExperimentError::NoSpace)
    }

    /// The values of a unit-cube point, clamped to the ranges.
    pub fn decode(&self, x: &[f64]) -> Vec<f64> {
        self.dims.iter().zip(x).map(|(d, u)| d.lo + u.clamp(0.0, 1.0) * (d.hi - d.lo)).collect()
    }

    /// The unit-cube point of values.
    pub fn encode(&self, v: &[f64]) -> Vec<f64> {
        self.dims.iter().zip(v).map(|(d, x)| ((x - d.lo) / (d.hi - d.lo)).clamp(0.0, 1.0)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encode_decode_round_trip_and_clamp() {
        let s = Space::expert18();
        assert_eq!(s.dims.len(), 18);
        let v: Vec<f64> = s.dims.iter().map(|d| 0.25 * d.lo + 0.75 * d.hi).collect();
        let back = s.decode(&s.encode(&v));
        for (a, b) in v.iter().zip(&back) {
            assert!((a - b).abs() < 1e-9);
        }
        let out = s.decode(&[2.0; 18]);
        assert_eq!(out[0], s.dims[0].hi);
    }

    #[test]
    fn the_corner_space_is_scalar_and_round_trips() {
        let s = Space::corner12();
        assert!(s.dims.iter().all(|d| d.indices.is_empty() && d.lo < d.hi));
        let v: Vec<f64> = s.dims.iter().map(|d| 0.5 * (d.lo + d.hi)).collect();
        for (a, b) in s.decode(&s.encode(&v)).iter().zip(&v) {
            assert!((a - b).abs() < 1e-12);
        }
    }
}
