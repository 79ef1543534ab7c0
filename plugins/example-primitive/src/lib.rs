//! An external primitive plugin for tacdiff: `press`, which moves its set-point along the hole
//! axis at a constant speed until the table or the hole's floor pushes back harder than a
//! threshold (success), or a timeout passes first (failure).
//!
//! Because the set-point keeps moving after contact, the spring of the impedance law presses
//! harder every tick: the threshold is reached for any stiffness above zero, within
//! `force_threshold_n / (stiffness_n_m * speed_m_s)` seconds of touching.
//!
//! Build it with `cargo build --release -p tacdiff-example-primitive` and list the library in a
//! task's `plugins:`; trees then name it as `action: {primitive: press}`. See
//! doc/plugin-kinds.md.

use tacdiff_abi::primitive::FEED_FORWARD_WRENCH;
use tacdiff_abi::{ExportPrimitive, ParamDecl, PrimitiveCommand, PrimitiveInput, PrimitiveStatus};

/// The primitive's parameters and what it latched at its start.
pub struct Press {
    speed_m_s: f64,
    threshold_n: f64,
    timeout_s: f64,
    stiffness: [f64; 6],
    damping_ratio: f64,
    start_position_m: [f64; 3],
    started_s: f64,
}

impl ExportPrimitive for Press {
    const PARAMS: &'static [ParamDecl] = &[
        ParamDecl::scalar(c"speed_m_s", c"m/s", 0.01, 1e-4, 0.5, c"set-point speed along the hole axis"),
        ParamDecl::scalar(
            c"force_threshold_n",
            c"N",
            5.0,
            0.1,
            200.0,
            c"succeed when the push-back along the hole axis exceeds this",
        ),
        ParamDecl::scalar(
            c"timeout_s",
            c"s",
            5.0,
            0.01,
            600.0,
            c"fail when the threshold is not reached by then",
        ),
        ParamDecl::scalar(c"stiffness_n_m", c"N/m", 800.0, 0.0, 1e5, c"translational stiffness"),
        ParamDecl::scalar(c"rotational_stiffness_nm_rad", c"Nm/rad", 60.0, 0.0, 1e4, c"rotational stiffness"),
        ParamDecl::scalar(c"damping_ratio", c"1", 1.0, 0.0, 5.0, c"damping D = 2 zeta sqrt(K)"),
    ];

    fn create(p: &[f64]) -> Result<Self, String> {
        let [speed_m_s, threshold_n, timeout_s, k, k_rot, damping_ratio] = *p else {
            return Err(format!("expected {} parameter values, got {}", Self::PARAMS.len(), p.len()));
        };
        Ok(Self {
            speed_m_s,
            threshold_n,
            timeout_s,
            stiffness: [k, k, k, k_rot, k_rot, k_rot],
            damping_ratio,
            start_position_m: [0.0; 3],
            started_s: 0.0,
        })
    }

    fn start(&mut self, input: &PrimitiveInput) -> Result<(), String> {
        self.start_position_m = input.position_m;
        self.started_s = input.time_s;
        Ok(())
    }

    fn tick(
        &mut self,
        input: &PrimitiveInput,
        cmd: &mut PrimitiveCommand,
    ) -> Result<PrimitiveStatus, String> {
        // A plugin bug made loud on purpose: the host catches this panic at the boundary.
        assert!(input.observation.iter().all(|x| x.is_finite()), "press: non-finite observation");
        // The observation's f_ext is in the TCP frame, whose z is the hole axis when aligned;
        // the table pushes back against it.
        let pushback_n = -input.observation[2];
        let elapsed_s = input.time_s - self.started_s;
        let axis = z_axis(input.hole_orientation);
        cmd.orientation = input.hole_orientation;
        cmd.acceleration = [0.0; 6];
        cmd.feed_forward = FEED_FORWARD_WRENCH;
        cmd.wrench = [0.0; 6];
        for r in 0..6 {
            for c in 0..6 {
                let diagonal = r == c;
                cmd.stiffness[r * 6 + c] = if diagonal { self.stiffness[r] } else { 0.0 };
                cmd.damping[r * 6 + c] =
                    if diagonal { 2.0 * self.damping_ratio * self.stiffness[r].sqrt() } else { 0.0 };
            }
        }
        if pushback_n > self.threshold_n {
            // Hold where it is: the spring relaxes instead of pressing on.
            cmd.position_m = input.position_m;
            cmd.twist = [0.0; 6];
            return Ok(PrimitiveStatus::Success);
        }
        if elapsed_s > self.timeout_s {
            return Ok(PrimitiveStatus::Failure);
        }
        let travel_m = self.speed_m_s * elapsed_s;
        for (i, a) in axis.iter().enumerate() {
            cmd.position_m[i] = self.start_position_m[i] + a * travel_m;
            cmd.twist[i] = a * self.speed_m_s;
            cmd.twist[3 + i] = 0.0;
        }
        Ok(PrimitiveStatus::Running)
    }
}

/// The z axis of a unit quaternion (w, x, y, z): the third column of its rotation matrix.
fn z_axis(q: [f64; 4]) -> [f64; 3] {
    let [w, x, y, z] = q;
    [2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y)]
}

tacdiff_abi::export_primitive!(
    Press,
    "press",
    "press along the hole axis until the push-back exceeds a force, or fail on a timeout (example external primitive)"
);
