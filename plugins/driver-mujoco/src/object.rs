//! Insertion objects: the peg's profile and the hole it fits, read from YAML (`trees/objects/`).
//!
//! Geometry conventions (used by the scene generator and the geometric penetration check):
//! - The peg frame is the TCP frame: origin at the centre of the peg's bottom face (the tip), z
//!   along the peg axis pointing out of the gripper (into the hole when inserting). The peg occupies
//!   z in [-length, 0]; its cross-section (the profile) lies in the x-y plane.
//! - The hole frame: origin at the centre of the hole's entry (top surface), z into the hole. The
//!   hole occupies z in [0, hole_depth]; its cross-section is the peg's profile grown by the
//!   clearance, in the same x-y axes (an aligned, inserted peg has its frame equal to the hole's).
//! - `clearance_m` is diametral: hole width minus peg width (hole diameter minus peg diameter); the
//!   gap on each side of a centred peg is half of it.

use serde::Deserialize;
use std::f64::consts::PI;
use std::fmt;
use std::path::Path;

/// The peg's cross-section.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Profile {
    /// A rectangle `size_x_m` x `size_y_m`, centred.
    Box {
        /// Width along the peg's x axis [m].
        size_x_m: f64,
        /// Width along the peg's y axis [m].
        size_y_m: f64,
    },
    /// A circle of diameter `diameter_m`.
    Cylinder {
        /// Diameter [m].
        diameter_m: f64,
        /// Number of thin boxes in the ring that forms the hole (default 48).
        #[serde(default = "default_ring_segments")]
        ring_segments: u32,
    },
    /// A regular polygon with `sides` sides of length `side_m`; one side is parallel to the y axis
    /// on the +x side.
    Prism {
        /// Number of sides (3..=16).
        sides: u32,
        /// Side length [m].
        side_m: f64,
    },
    /// A key-like blade: the union of axis-aligned rectangles `[x0, y0, x1, y1]` [m] in the peg's
    /// x-y plane. The hole is the union of the same rectangles grown by half the clearance.
    Key {
        /// Rectangles `[x_min, y_min, x_max, y_max]` [m].
        rects: Vec<[f64; 4]>,
    },
}

fn default_ring_segments() -> u32 {
    48
}

fn default_friction() -> f64 {
    0.3
}

fn default_grasp_depth() -> f64 {
    0.015
}

fn default_wall() -> f64 {
    0.015
}

fn default_density() -> f64 {
    2700.0
}

/// One insertion object: peg, hole and the suggested success depth.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    /// Short name (`cuboid`, `key`, ...).
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// The peg's cross-section.
    pub profile: Profile,
    /// Peg length along its axis [m].
    pub length_m: f64,
    /// Diametral clearance: hole width minus peg width [m].
    pub clearance_m: f64,
    /// Hole depth below the entry [m].
    pub hole_depth_m: f64,
    /// Suggested insertion depth of the TCP (peg tip) counted as a success [m].
    pub success_depth_m: f64,
    /// Coulomb friction coefficient between peg and hole.
    #[serde(default = "default_friction")]
    pub friction: f64,
    /// How far the peg's top end sits inside the gripper, above the hand's TCP [m].
    #[serde(default = "default_grasp_depth")]
    pub grasp_depth_m: f64,
    /// Thickness of the material around the hole [m].
    #[serde(default = "default_wall")]
    pub wall_m: f64,
    /// Peg density [kg/m^3] (its mass and inertia follow from the geometry).
    #[serde(default = "default_density")]
    pub density_kg_m3: f64,
    /// 45-degree chamfer (edge break) on the edges of the peg's tip face: leg length [m]. 0 (the
    /// default) is a sharp edge. Box, cylinder and prism profiles (doc/simulation.md).
    #[serde(default)]
    pub peg_chamfer_m: f64,
    /// 45-degree chamfer on the hole's entry edge: leg length [m]; 0 (the default) is sharp.
    #[serde(default)]
    pub hole_chamfer_m: f64,
}

/// A bad object file: which file, where, which field, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectError {
    /// The file (or `<string>`).
    pub file: String,
    /// 1-based line, when known.
    pub line: Option<usize>,
    /// 1-based column, when known.
    pub column: Option<usize>,
    /// The offending field (dotted path), when known.
    pub field: Option<String>,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for ObjectError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
            if let Some(c) = self.column {
                write!(f, ":{c}")?;
            }
        }
        write!(f, ": ")?;
        if let Some(field) = &self.field {
            write!(f, "field `{field}`: ")?;
        }
        write!(f, "{}", self.message)
    }
}

impl std::error::Error for ObjectError {}

impl ObjectSpec {
    /// Reads and validates an object file.
    pub fn from_file(path: &Path) -> Result<Self, ObjectError> {
        let file = path.display().to_string();
        let text = tacdiff_core::files::read_text(path).map_err(|e| ObjectError {
            file: file.clone(),
            line: None,
            column: None,
            field: None,
            message: format!("cannot read object file: {e}"),
        })?;
        Self::from_yaml(&text, &file)
    }

    /// Parses and validates an object from YAML text; `file` names it in errors.
    pub fn from_yaml(text: &str, file: &str) -> Result<Self, ObjectError> {
        let spec: ObjectSpec = serde_yaml::from_str(text).map_err(|e| {
            let loc = e.location();
            // The file's contents are never repeated (a long quoted value is dropped).
            let message = tacdiff_core::diag::redact_contents(&e.to_string());
            // serde_yaml prefixes the path ("profile: unknown variant ..."); keep its words.
            ObjectError {
                file: file.to_string(),
                line: loc.as_ref().map(|l| l.line()),
                column: loc.as_ref().map(|l| l.column()),
                field: None,
                message,
            }
        })?;
        spec.validate(text, file)?;
        Ok(spec)
    }

    fn validate(&self, text: &str, file: &str) -> Result<(), ObjectError> {
        // Positions from core's source map: the exact key path, not the first `key:` anywhere.
        let map = tacdiff_core::diag::SourceMap::new(Path::new(file), text);
        let fail = |field: &str, message: String| {
            let loc = map.has(field).then(|| map.position(field));
            ObjectError {
                file: file.to_string(),
                line: loc.map(|l| l.0),
                column: loc.map(|l| l.1),
                field: Some(field.to_string()),
                message,
            }
        };
        let positive = |field: &str, v: f64, max: f64| -> Result<(), ObjectError> {
            if !(v.is_finite() && v > 0.0 && v <= max) {
                return Err(fail(field, format!("must be a number in (0, {max}], got {v}")));
            }
            Ok(())
        };
        match &self.profile {
            Profile::Box { size_x_m, size_y_m } => {
                positive("profile.size_x_m", *size_x_m, 0.5)?;
                positive("profile.size_y_m", *size_y_m, 0.5)?;
            }
            Profile::Cylinder { diameter_m, ring_segments } => {
                positive("profile.diameter_m", *diameter_m, 0.5)?;
                if !(8..=256).contains(ring_segments) {
                    return Err(fail(
                        "profile.ring_segments",
                        format!("must be in 8..=256, got {ring_segments}"),
                    ));
                }
            }
            Profile::Prism { sides, side_m } => {
                if !(3..=16).contains(sides) {
                    return Err(fail("profile.sides", format!("must be in 3..=16, got {sides}")));
                }
                positive("profile.side_m", *side_m, 0.5)?;
            }
            Profile::Key { rects } => {
                if rects.is_empty() {
                    return Err(fail("profile.rects", "needs at least one rectangle".into()));
                }
                for (i, r) in rects.iter().enumerate() {
                    if r.iter().any(|v| !v.is_finite() || v.abs() > 0.5) || r[2] <= r[0] || r[3] <= r[1] {
                        return Err(fail(
                            "profile.rects",
                            format!(
                                "rectangle {i} must be [x_min, y_min, x_max, y_max] with x_max > x_min, y_max > y_min (|v| <= 0.5 m), got {r:?}"
                            ),
                        ));
                    }
                }
            }
        }
        positive("length_m", self.length_m, 1.0)?;
        if !(self.clearance_m.is_finite() && self.clearance_m >= 0.0) {
            return Err(fail(
                "clearance_m",
                format!("must be >= 0 (diametral clearance in m), got {}", self.clearance_m),
            ));
        }
        let width = self.min_width();
        if self.clearance_m >= width {
            return Err(fail(
                "clearance_m",
                format!("{} m is not smaller than the peg's smallest width {width} m", self.clearance_m),
            ));
        }
        positive("hole_depth_m", self.hole_depth_m, 1.0)?;
        if self.hole_depth_m > self.length_m - self.grasp_depth_m {
            return Err(fail(
                "hole_depth_m",
                format!(
                    "{} m is deeper than the peg reaches below the gripper (length_m - grasp_depth_m = {} m)",
                    self.hole_depth_m,
                    self.length_m - self.grasp_depth_m
                ),
            ));
        }
        if !(self.success_depth_m.is_finite()
            && self.success_depth_m > 0.0
            && self.success_depth_m <= self.hole_depth_m)
        {
            return Err(fail(
                "success_depth_m",
                format!("must be in (0, hole_depth_m = {}], got {}", self.hole_depth_m, self.success_depth_m),
            ));
        }
        if !(self.friction.is_finite() && (0.0..=2.0).contains(&self.friction)) {
            return Err(fail("friction", format!("must be in [0, 2], got {}", self.friction)));
        }
        if !(self.grasp_depth_m.is_finite()
            && self.grasp_depth_m >= 0.0
            && self.grasp_depth_m < self.length_m)
        {
            return Err(fail(
                "grasp_depth_m",
                format!("must be in [0, length_m), got {}", self.grasp_depth_m),
            ));
        }
        positive("wall_m", self.wall_m, 0.2)?;
        positive("density_kg_m3", self.density_kg_m3, 30000.0)?;
        self.check_chamfers().map_err(|(field, message)| fail(field, message))
    }

    /// Checks the chamfer sizes: (field, message) of the first bad one.
    pub fn check_chamfers(&self) -> Result<(), (&'static str, String)> {
        let width = self.min_width();
        for (field, c, limit, what) in [
            ("peg_chamfer_m", self.peg_chamfer_m, 0.25 * width, "a quarter of the peg's smallest width"),
            (
                "hole_chamfer_m",
                self.hole_chamfer_m,
                (0.5 * self.wall_m).min(0.5 * self.hole_depth_m),
                "half of wall_m and of hole_depth_m",
            ),
        ] {
            if c > 0.0 && matches!(self.profile, Profile::Key { .. }) {
                return Err((
                    field,
                    "chamfers are modelled for box, cylinder and prism profiles, not for key".into(),
                ));
            }
            if !(c.is_finite() && c >= 0.0 && c <= limit) {
                return Err((field, format!("must be in [0, {limit}] m ({what}), got {c}")));
            }
        }
        Ok(())
    }

    /// The peg's smallest cross-section width [m].
    pub fn min_width(&self) -> f64 {
        match &self.profile {
            Profile::Box { size_x_m, size_y_m } => size_x_m.min(*size_y_m),
            Profile::Cylinder { diameter_m, .. } => *diameter_m,
            Profile::Prism { sides, side_m } => 2.0 * apothem(*sides, *side_m),
            Profile::Key { rects } => {
                rects.iter().map(|r| (r[2] - r[0]).min(r[3] - r[1])).fold(f64::INFINITY, f64::min)
            }
        }
    }

    /// Whether the peg is round (a cylinder: MuJoCo needs multi-point CCD for it).
    pub fn is_round(&self) -> bool {
        matches!(self.profile, Profile::Cylinder { .. })
    }

    /// Radius of the smallest circle around the profile's origin that holds the profile [m].
    pub fn outer_radius(&self) -> f64 {
        match &self.profile {
            Profile::Box { size_x_m, size_y_m } => 0.5 * size_x_m.hypot(*size_y_m),
            Profile::Cylinder { diameter_m, .. } => 0.5 * diameter_m,
            Profile::Prism { sides, side_m } => apothem(*sides, *side_m) / (PI / *sides as f64).cos(),
            Profile::Key { rects } => rects
                .iter()
                .flat_map(|r| [(r[0], r[1]), (r[2], r[1]), (r[0], r[3]), (r[2], r[3])])
                .map(|(x, y)| x.hypot(y))
                .fold(0.0, f64::max),
        }
    }

    /// Cross-section area of the peg [m^2].
    pub fn area(&self) -> f64 {
        match &self.profile {
            Profile::Box { size_x_m, size_y_m } => size_x_m * size_y_m,
            Profile::Cylinder { diameter_m, .. } => PI * 0.25 * diameter_m * diameter_m,
            Profile::Prism { sides, side_m } => 0.5 * *sides as f64 * side_m * apothem(*sides, *side_m),
            // Overlaps counted twice: keep key rectangles disjoint (the shipped one is).
            Profile::Key { rects } => rects.iter().map(|r| (r[2] - r[0]) * (r[3] - r[1])).sum(),
        }
    }

    /// Peg mass [kg].
    pub fn peg_mass(&self) -> f64 {
        self.area() * self.length_m * self.density_kg_m3
    }

    /// Boundary points of the peg's profile in its x-y plane (vertices, or samples on a circle /
    /// on the edges of key rectangles), for the geometric penetration check.
    pub fn profile_samples(&self) -> Vec<[f64; 2]> {
        match &self.profile {
            Profile::Box { size_x_m, size_y_m } => {
                let (hx, hy) = (0.5 * size_x_m, 0.5 * size_y_m);
                vec![[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]]
            }
            Profile::Cylinder { diameter_m, .. } => {
                let r = 0.5 * diameter_m;
                (0..720).map(|i| i as f64 * 2.0 * PI / 720.0).map(|a| [r * a.cos(), r * a.sin()]).collect()
            }
            Profile::Prism { sides, side_m } => prism_vertices(*sides, *side_m, 0.0),
            Profile::Key { rects } => {
                let mut out = Vec::new();
                for r in rects {
                    for k in 0..=8 {
                        let t = k as f64 / 8.0;
                        let x = r[0] + t * (r[2] - r[0]);
                        let y = r[1] + t * (r[3] - r[1]);
                        out.extend_from_slice(&[[x, r[1]], [x, r[3]], [r[0], y], [r[2], y]]);
                    }
                }
                out
            }
        }
    }

    /// How far a point (hole-frame x, y) lies outside the hole's cross-section [m]: 0 inside, the
    /// distance to the hole region outside (how deep it would sit in the walls).
    pub fn outside_hole(&self, x: f64, y: f64) -> f64 {
        let g = 0.5 * self.clearance_m;
        match &self.profile {
            Profile::Box { size_x_m, size_y_m } => rect_distance(
                x,
                y,
                [-0.5 * size_x_m - g, -0.5 * size_y_m - g, 0.5 * size_x_m + g, 0.5 * size_y_m + g],
            ),
            Profile::Cylinder { diameter_m, .. } => (x.hypot(y) - (0.5 * diameter_m + g)).max(0.0),
            Profile::Prism { sides, side_m } => {
                let a = apothem(*sides, *side_m) + g;
                let mut worst: f64 = 0.0;
                for k in 0..*sides {
                    let th = 2.0 * PI * k as f64 / *sides as f64;
                    worst = worst.max(x * th.cos() + y * th.sin() - a);
                }
                worst
            }
            Profile::Key { rects } => rects
                .iter()
                .map(|r| rect_distance(x, y, [r[0] - g, r[1] - g, r[2] + g, r[3] + g]))
                .fold(f64::INFINITY, f64::min),
        }
    }
}

fn rect_distance(x: f64, y: f64, r: [f64; 4]) -> f64 {
    let dx = (r[0] - x).max(x - r[2]).max(0.0);
    let dy = (r[1] - y).max(y - r[3]).max(0.0);
    dx.hypot(dy)
}

/// Apothem (centre-to-side distance) of a regular polygon.
pub fn apothem(sides: u32, side: f64) -> f64 {
    side / (2.0 * (PI / sides as f64).tan())
}

/// Vertices of the regular polygon with the given side, grown outward by `grow` (apothem + grow);
/// face k has its outward normal at angle 2 pi k / sides.
pub fn prism_vertices(sides: u32, side: f64, grow: f64) -> Vec<[f64; 2]> {
    let n = sides as f64;
    let r = (apothem(sides, side) + grow) / (PI / n).cos();
    (0..sides)
        .map(|k| {
            let a = 2.0 * PI * (k as f64 + 0.5) / n;
            [r * a.cos(), r * a.sin()]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_name_the_line_and_column_of_the_field() {
        let t = "name: x\nprofile:\n  kind: box\n  size_x_m: 1\n  size_y_m: 0.01\nlength_m: 0.05\nclearance_m: 0.0001\nhole_depth_m: 0.03\nsuccess_depth_m: 0.02\n";
        let e = ObjectSpec::from_yaml(t, "o.yaml").expect_err("a 1 m peg");
        assert_eq!((e.line, e.column, e.field.as_deref()), (Some(4), Some(3), Some("profile.size_x_m")));
        assert!(e.to_string().starts_with("o.yaml:4:3: field `profile.size_x_m`: "), "{e}");
    }

    #[test]
    fn prism_geometry() {
        let a = apothem(8, 0.011);
        assert!((a - 0.013_278).abs() < 1e-5);
        let v = prism_vertices(8, 0.011, 0.0);
        let side = ((v[0][0] - v[1][0]).powi(2) + (v[0][1] - v[1][1]).powi(2)).sqrt();
        assert!((side - 0.011).abs() < 1e-12);
    }
}
