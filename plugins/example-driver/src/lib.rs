//! An external driver plugin for tacdiff: `table_body`, a free rigid body under gravity above a
//! table with a square hole, its tool point in penalty contact with the table top, the hole's
//! walls and its floor.
//!
//! The seven "joints" are the body's Cartesian coordinates (x, y, z [m], rotation vector [rad],
//! one unused): the Jacobian is [I6 | 0], the mass matrix diag(m, m, m, I, I, I, 1) and g(q) holds
//! the weight m g on z, which the host's control law compensates (`adds_gravity` is 0). Contact
//! acts at the tool point only, without friction; the body's guides add viscous damping. A body
//! that moves faster than `max_speed_m_s` makes the driver fault, as a robot's speed monitor would.
//!
//! Build it with `cargo build --release -p tacdiff-example-driver` and list the library in a
//! task's `plugins:`. See doc/plugin-kinds.md.

use tacdiff_abi::driver::JOINTS;
use tacdiff_abi::{DriverContext, DriverInfo, DriverState, ExportDriver, ParamDecl, TrialSetup};

/// Integration substeps per control period (semi-implicit Euler): the contact spring of
/// 20 kN/m on 2 kg has a period of 63 ms, far longer than a 0.1 ms substep.
const SUBSTEPS: usize = 10;

type V3 = [f64; 3];
/// Unit quaternion (w, x, y, z).
type Q = [f64; 4];

/// The body, its world and the last command.
pub struct TableBody {
    mass_kg: f64,
    inertia_kg_m2: f64,
    gravity_m_s2: f64,
    guide_damping_n_s_m: f64,
    half_width_m: f64,
    depth_m: f64,
    contact_stiffness_n_m: f64,
    contact_damping_n_s_m: f64,
    start_height_m: f64,
    perturbation_m: f64,
    offset_m: [f64; 2],
    max_speed_m_s: f64,
    nominal_hole: (V3, Q),
    hole: (V3, Q),
    position: V3,
    rotation: Q,
    velocity: V3,
    angular: V3,
    /// Contact force on the tool point, base frame [N].
    contact: V3,
    tau: [f64; JOINTS],
    time_s: f64,
}

const PERIOD_S: f64 = 0.001;

impl ExportDriver for TableBody {
    const PARAMS: &'static [ParamDecl] = &[
        ParamDecl::scalar(c"mass_kg", c"kg", 2.0, 0.01, 100.0, c"mass of the body"),
        ParamDecl::scalar(
            c"inertia_kg_m2",
            c"kg m^2",
            0.02,
            1e-5,
            10.0,
            c"rotational inertia about each axis",
        ),
        ParamDecl::scalar(c"gravity_m_s2", c"m/s^2", 9.81, 0.0, 20.0, c"gravity along the base frame's -z"),
        ParamDecl::scalar(
            c"guide_damping_n_s_m",
            c"N s/m",
            1.0,
            0.0,
            1000.0,
            c"viscous damping of the translation",
        ),
        ParamDecl::scalar(c"hole_width_m", c"m", 0.01, 0.0, 1.0, c"side of the square hole"),
        ParamDecl::scalar(c"hole_depth_m", c"m", 0.05, 0.0, 1.0, c"depth of the hole"),
        ParamDecl::scalar(
            c"contact_stiffness_n_m",
            c"N/m",
            20_000.0,
            1.0,
            1e7,
            c"stiffness of the table, walls and floor",
        ),
        ParamDecl::scalar(
            c"contact_damping_ratio",
            c"1",
            1.0,
            0.0,
            5.0,
            c"contact damping, of critical for the body's mass",
        ),
        ParamDecl::scalar(
            c"start_height_m",
            c"m",
            0.05,
            0.0,
            1.0,
            c"start height of the tool point above the nominal hole",
        ),
        ParamDecl::scalar(
            c"perturbation_m",
            c"m",
            0.0,
            0.0,
            0.1,
            c"uniform +- shift of the true hole in x and y, per seed",
        ),
        ParamDecl::scalar(
            c"hole_offset_x_m",
            c"m",
            0.0,
            -0.1,
            0.1,
            c"fixed shift of the true hole along the hole frame's x",
        ),
        ParamDecl::scalar(
            c"hole_offset_y_m",
            c"m",
            0.0,
            -0.1,
            0.1,
            c"fixed shift of the true hole along the hole frame's y",
        ),
        ParamDecl::scalar(
            c"max_speed_m_s",
            c"m/s",
            1.0,
            1e-3,
            10.0,
            c"the driver faults when the body moves faster",
        ),
    ];

    fn create(p: &[f64], context: &DriverContext) -> Result<Self, String> {
        let [
            mass_kg,
            inertia_kg_m2,
            gravity_m_s2,
            guide_damping_n_s_m,
            width,
            depth_m,
            k,
            zeta,
            start,
            perturb,
            ox,
            oy,
            vmax,
        ] = *p
        else {
            return Err(format!("expected {} parameter values, got {}", Self::PARAMS.len(), p.len()));
        };
        let hole = (context.hole_position_m, normalise(context.hole_orientation));
        Ok(Self {
            mass_kg,
            inertia_kg_m2,
            gravity_m_s2,
            guide_damping_n_s_m,
            half_width_m: 0.5 * width,
            depth_m,
            contact_stiffness_n_m: k,
            contact_damping_n_s_m: 2.0 * zeta * (k * mass_kg).sqrt(),
            start_height_m: start,
            perturbation_m: perturb,
            offset_m: [ox, oy],
            max_speed_m_s: vmax,
            nominal_hole: hole,
            hole,
            position: [0.0; 3],
            rotation: hole.1,
            velocity: [0.0; 3],
            angular: [0.0; 3],
            contact: [0.0; 3],
            tau: [0.0; JOINTS],
            time_s: 0.0,
        })
    }

    fn info(&self) -> DriverInfo {
        DriverInfo {
            period_s: PERIOD_S,
            torque_limit: [200.0, 200.0, 200.0, 20.0, 20.0, 20.0, 1.0],
            torque_rate_limit: 100_000.0,
            command_delay_ticks: 0,
            adds_gravity: 0,
            simulated: 1,
        }
    }

    fn start_trial(&mut self, seed: u64) -> Result<TrialSetup, String> {
        let mut rng = SplitMix(seed);
        let mut shift = self.offset_m;
        for s in &mut shift {
            *s += self.perturbation_m * (2.0 * rng.unit() - 1.0);
        }
        let (h, qh) = self.nominal_hole;
        self.hole = (add(h, rotate(qh, [shift[0], shift[1], 0.0])), qh);
        // Above the nominal hole: against its z axis, which points into the table.
        self.position = add(h, rotate(qh, [0.0, 0.0, -self.start_height_m]));
        self.rotation = qh;
        self.velocity = [0.0; 3];
        self.angular = [0.0; 3];
        self.contact = [0.0; 3];
        // Held against gravity by its guides until the first command.
        self.tau = self.gravity();
        self.time_s = 0.0;
        Ok(TrialSetup {
            has_true_hole: 1,
            true_hole_position_m: self.hole.0,
            true_hole_orientation: self.hole.1,
        })
    }

    fn read(&mut self, s: &mut DriverState) -> Result<(), String> {
        let rv = rotation_vector(self.rotation);
        s.time_s = self.time_s;
        s.q = [self.position[0], self.position[1], self.position[2], rv[0], rv[1], rv[2], 0.0];
        s.dq = [
            self.velocity[0],
            self.velocity[1],
            self.velocity[2],
            self.angular[0],
            self.angular[1],
            self.angular[2],
            0.0,
        ];
        s.tau_measured = self.tau;
        s.position_m = self.position;
        s.orientation = self.rotation;
        s.twist.copy_from_slice(&s.dq[..6]);
        let f_tcp = rotate(conjugate(self.rotation), self.contact);
        s.external_wrench = [f_tcp[0], f_tcp[1], f_tcp[2], 0.0, 0.0, 0.0];
        s.mass = [0.0; JOINTS * JOINTS];
        let diag = [
            self.mass_kg,
            self.mass_kg,
            self.mass_kg,
            self.inertia_kg_m2,
            self.inertia_kg_m2,
            self.inertia_kg_m2,
            1.0,
        ];
        for (i, m) in diag.iter().enumerate() {
            s.mass[i * JOINTS + i] = *m;
        }
        s.coriolis = [0.0; JOINTS];
        s.gravity = self.gravity();
        s.jacobian = [0.0; 6 * JOINTS];
        for i in 0..6 {
            s.jacobian[i * JOINTS + i] = 1.0;
        }
        // Body Jacobian: the twist in the TCP frame, blockdiag(R^T, R^T) [I6 | 0].
        let r_t = matrix(conjugate(self.rotation));
        s.body_jacobian = [0.0; 6 * JOINTS];
        for block in [0, 3] {
            for (r, row) in r_t.iter().enumerate() {
                for (c, x) in row.iter().enumerate() {
                    s.body_jacobian[(block + r) * JOINTS + block + c] = *x;
                }
            }
        }
        Ok(())
    }

    fn write(&mut self, tau: &[f64; JOINTS]) -> Result<(), String> {
        // A plugin bug made loud on purpose: the host catches this panic at the boundary and
        // ends the trial with the message, instead of the process aborting.
        assert!(tau.iter().all(|t| t.is_finite()), "table_body: non-finite torque command {tau:?}");
        self.tau = *tau;
        let dt = PERIOD_S / SUBSTEPS as f64;
        let weight = self.gravity();
        for _ in 0..SUBSTEPS {
            self.contact = self.contact_force();
            for i in 0..3 {
                let f = tau[i] - weight[i] + self.contact[i] - self.guide_damping_n_s_m * self.velocity[i];
                self.velocity[i] += f / self.mass_kg * dt;
                self.angular[i] += tau[3 + i] / self.inertia_kg_m2 * dt;
                self.position[i] += self.velocity[i] * dt;
            }
            let step = [self.angular[0] * dt, self.angular[1] * dt, self.angular[2] * dt];
            self.rotation = normalise(multiply(from_rotation_vector(step), self.rotation));
        }
        self.time_s += PERIOD_S;
        let speed = norm(self.velocity);
        if speed > self.max_speed_m_s {
            // The error path may allocate; the steady path above does not.
            return Err(format!(
                "speed monitor: the body moves at {speed:.3} m/s, above max_speed_m_s = {} m/s",
                self.max_speed_m_s
            ));
        }
        Ok(())
    }
}

impl TableBody {
    /// g(q): the torque that holds the body against its weight.
    fn gravity(&self) -> [f64; JOINTS] {
        [0.0, 0.0, self.mass_kg * self.gravity_m_s2, 0.0, 0.0, 0.0, 0.0]
    }

    /// Penalty contact of the tool point with the table: the top (hole frame z = 0, z pointing
    /// into the table), the hole's four walls and its floor. The nearest face pushes the point
    /// back out, with a spring on the penetration and a damper on the velocity into the face.
    fn contact_force(&self) -> V3 {
        let (h, qh) = self.hole;
        let inv = conjugate(qh);
        let p = rotate(inv, sub(self.position, h));
        let v = rotate(inv, self.velocity);
        let hw = self.half_width_m;
        if p[2] <= 0.0 {
            return [0.0; 3];
        }
        let in_x = p[0].abs() < hw;
        let in_y = p[1].abs() < hw;
        // (penetration [m], outward normal in the hole frame)
        let face = if in_x && in_y {
            if p[2] <= self.depth_m {
                return [0.0; 3];
            }
            (p[2] - self.depth_m, [0.0, 0.0, -1.0])
        } else {
            let mut best = (p[2], [0.0, 0.0, -1.0]);
            if p[2] < self.depth_m {
                // Inside the table beside the hole: a wall is nearer when the point came in
                // through it.
                for axis in 0..2 {
                    let pen = p[axis].abs() - hw;
                    if pen > 0.0 && pen < best.0 {
                        let mut n = [0.0; 3];
                        n[axis] = -p[axis].signum();
                        best = (pen, n);
                    }
                }
            }
            best
        };
        let (pen, n) = face;
        let into = -(n[0] * v[0] + n[1] * v[1] + n[2] * v[2]);
        let f = (self.contact_stiffness_n_m * pen + self.contact_damping_n_s_m * into).max(0.0);
        rotate(qh, [n[0] * f, n[1] * f, n[2] * f])
    }
}

/// A small deterministic generator (SplitMix64) for the per-seed hole shift.
struct SplitMix(u64);

impl SplitMix {
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn norm(a: V3) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

fn normalise(q: Q) -> Q {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    if n > 0.0 { [q[0] / n, q[1] / n, q[2] / n, q[3] / n] } else { [1.0, 0.0, 0.0, 0.0] }
}

fn conjugate(q: Q) -> Q {
    [q[0], -q[1], -q[2], -q[3]]
}

fn multiply(a: Q, b: Q) -> Q {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

/// Rotation matrix of a unit quaternion.
fn matrix(q: Q) -> [[f64; 3]; 3] {
    let [w, x, y, z] = q;
    [
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
        [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
        [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
    ]
}

fn rotate(q: Q, v: V3) -> V3 {
    let m = matrix(q);
    [
        m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
        m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
        m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
    ]
}

fn from_rotation_vector(r: V3) -> Q {
    let angle = norm(r);
    if angle < 1e-12 {
        return normalise([1.0, 0.5 * r[0], 0.5 * r[1], 0.5 * r[2]]);
    }
    let s = (0.5 * angle).sin() / angle;
    [(0.5 * angle).cos(), r[0] * s, r[1] * s, r[2] * s]
}

/// Rotation vector (axis times angle in [0, pi]) of a unit quaternion.
fn rotation_vector(q: Q) -> V3 {
    let q = if q[0] < 0.0 { [-q[0], -q[1], -q[2], -q[3]] } else { q };
    let s = norm([q[1], q[2], q[3]]);
    if s < 1e-12 {
        return [2.0 * q[1], 2.0 * q[2], 2.0 * q[3]];
    }
    let angle = 2.0 * s.atan2(q[0]);
    [q[1] / s * angle, q[2] / s * angle, q[3] / s * angle]
}

#[cfg(not(feature = "simulate-abi-mismatch"))]
tacdiff_abi::export_driver!(
    TableBody,
    "table_body",
    "rigid body under gravity over a table with a square hole, tool-point contact (example external driver)"
);

#[cfg(feature = "simulate-abi-mismatch")]
tacdiff_abi::export_driver!(
    TableBody,
    "table_body",
    "the example driver built with a wrong ABI version (test fixture)",
    tacdiff_abi::API_VERSION + 1
);
