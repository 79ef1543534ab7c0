//! Poses across the C ABI: a position [m] and a unit quaternion (w, x, y, z), as the driver and
//! primitive structs carry them.

use crate::nalgebra::{Quaternion, Translation3, UnitQuaternion};
use crate::spatial::Pose;

/// A rotation as the ABI's (w, x, y, z).
pub(super) fn quaternion(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.w, q.i, q.j, q.k]
}

/// A pose from the ABI's position [m] and (w, x, y, z) quaternion, renormalised.
pub(super) fn pose(position: &[f64; 3], orientation: &[f64; 4]) -> Pose {
    let [w, x, y, z] = *orientation;
    Pose::from_parts(
        Translation3::new(position[0], position[1], position[2]),
        UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
    )
}
