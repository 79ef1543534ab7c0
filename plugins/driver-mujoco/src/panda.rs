//! The Franka Emika Panda's published parameters (modified DH kinematics, Gaz et al. 2019
//! dynamics, limits), from which the scene generator writes the arm's MJCF.

/// Modified-DH rows (a_{i-1} [m], d_i [m], alpha_{i-1} [rad]) for joints 1..7.
pub const DH: [(f64, f64, f64); 7] = [
    (0.0, 0.333, 0.0),
    (0.0, 0.0, -std::f64::consts::FRAC_PI_2),
    (0.0, 0.316, std::f64::consts::FRAC_PI_2),
    (0.0825, 0.0, std::f64::consts::FRAC_PI_2),
    (-0.0825, 0.384, -std::f64::consts::FRAC_PI_2),
    (0.0, 0.0, std::f64::consts::FRAC_PI_2),
    (0.088, 0.0, std::f64::consts::FRAC_PI_2),
];

/// Flange offset along link 7's z [m].
pub const FLANGE_D: f64 = 0.107;
/// Franka Hand mass [kg].
pub const HAND_MASS: f64 = 0.6544;
/// The hand's TCP (between the fingertips) beyond the flange along z [m].
pub const HAND_TCP_D: f64 = 0.1034;
/// The hand's rotation about the flange's z [rad].
pub const HAND_YAW: f64 = -std::f64::consts::FRAC_PI_4;
/// Assumed centre of mass of the hand in the flange frame [m] (not published; a box-like hand
/// body just beyond the flange).
pub const HAND_COM: [f64; 3] = [0.0, 0.0, 0.045];
/// Assumed principal inertia of the hand about its COM [kg m^2] (a 0.65 kg block about
/// 0.20 x 0.07 x 0.09 m, long along the finger-opening axis).
pub const HAND_INERTIA: [f64; 3] = [0.0028, 0.0007, 0.0025];

/// Link masses [kg] (Gaz et al. 2019).
pub const MASS: [f64; 7] = [4.970684, 0.646926, 3.228604, 3.587895, 1.225946, 1.666555, 0.735522];

/// Link centres of mass in each link frame [m] (Gaz et al. 2019; link 1's z is not identifiable
/// from joint torques, -0.175 used).
pub const COM: [[f64; 3]; 7] = [
    [3.875e-3, 2.081e-3, -0.175],
    [-3.141e-3, -2.872e-2, 3.495e-3],
    [2.7518e-2, 3.9252e-2, -6.6502e-2],
    [-5.317e-2, 1.04419e-1, 2.7454e-2],
    [-1.1953e-2, 4.1065e-2, -3.8437e-2],
    [6.0149e-2, -1.4117e-2, -1.0517e-2],
    [1.0517e-2, -4.252e-3, 6.1597e-2],
];

/// Inertia about the COM (Ixx, Iyy, Izz, Ixy, Ixz, Iyz) [kg m^2] (Gaz et al. 2019).
pub const INERTIA: [[f64; 6]; 7] = [
    [7.0337e-1, 7.0661e-1, 9.1170e-3, -1.3900e-4, 6.7720e-3, 1.9169e-2],
    [7.9620e-3, 2.8110e-2, 2.5995e-2, -3.9250e-3, 1.0254e-2, 7.0400e-4],
    [3.7242e-2, 3.6155e-2, 1.0830e-2, -4.7610e-3, -1.1396e-2, -1.2805e-2],
    [2.5853e-2, 1.9552e-2, 2.8323e-2, 7.7960e-3, -1.3320e-3, 8.6410e-3],
    [3.5549e-2, 2.9474e-2, 8.6270e-3, -2.1170e-3, -4.0370e-3, 2.2900e-4],
    [1.9640e-3, 4.3540e-3, 5.4330e-3, 1.0900e-4, -1.1580e-3, 3.4100e-4],
    [1.2516e-2, 1.0027e-2, 4.8150e-3, -4.2800e-4, -1.1960e-3, -7.4100e-4],
];

/// Joint position limits [rad].
pub const Q_MIN: [f64; 7] = [-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973];
/// Joint position limits [rad].
pub const Q_MAX: [f64; 7] = [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973];
/// Joint torque limits [Nm].
pub const TAU_MAX: [f64; 7] = [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0];
/// Torque rate limit [Nm/s].
pub const TAU_RATE_MAX: f64 = 1000.0;
/// A common ready pose [rad].
pub const Q_READY: [f64; 7] = [
    0.0,
    -std::f64::consts::FRAC_PI_4,
    0.0,
    -3.0 * std::f64::consts::FRAC_PI_4,
    0.0,
    std::f64::consts::FRAC_PI_2,
    std::f64::consts::FRAC_PI_4,
];

/// Viscous joint friction [Nm s/rad]: |f_v| of Gaz et al. 2019, as MuJoCo joint damping.
pub const DAMPING: [f64; 7] = [0.0665, 0.1987, 0.0399, 0.2257, 0.1023, 0.0132, 0.0638];

/// Coulomb joint friction f_c [Nm] of Gaz et al. 2019 (identified on the link-side joint torque
/// sensors, so it is what remains under FCI torque control); MuJoCo `frictionloss` when the
/// driver's `joint_coulomb_friction` is on.
pub const COULOMB: [f64; 7] = [0.245, 0.1523, 0.1827, 0.3591, 0.2669, 0.1658, 0.2109];

/// Reflected rotor inertia [kg m^2] as MuJoCo joint armature: an assumption of the order of a
/// harmonic-drive joint (rotor inertia times gear ratio squared). It keeps the wrist's effective
/// inertia realistic so an explicit 1 kHz impedance loop with the usual gains is stable.
pub const ARMATURE: [f64; 7] = [0.1, 0.1, 0.1, 0.1, 0.05, 0.05, 0.05];
