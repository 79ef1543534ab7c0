//! The values scripts can read, written by the executor once per tick through atomics (never a
//! lock the loop could block on).

use rhai::Engine;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

const TIME: usize = 0;
const DEPTH: usize = 1;
const F_EXT: usize = 2;
const F_IN: usize = 8;
const TWIST: usize = 14;
const HOLE_POS: usize = 20;
const LEN: usize = 23;

/// Shared signal block.
#[derive(Debug)]
pub struct Signals {
    values: [AtomicU64; LEN],
}

impl Default for Signals {
    fn default() -> Self {
        Self { values: std::array::from_fn(|_| AtomicU64::new(0)) }
    }
}

/// A snapshot the executor publishes.
#[derive(Clone, Copy, Debug, Default)]
pub struct SignalValues<'a> {
    /// Trial time [s].
    pub time_s: f64,
    /// Depth along the nominal hole axis [m].
    pub depth_m: f64,
    /// The 18 observation values.
    pub observation: Option<&'a [f64; 18]>,
    /// TCP position in the nominal hole frame [m].
    pub hole_position: [f64; 3],
}

impl Signals {
    fn set(&self, i: usize, v: f64) {
        self.values[i].store(v.to_bits(), Ordering::Relaxed);
    }

    fn get(&self, i: usize) -> f64 {
        f64::from_bits(self.values[i].load(Ordering::Relaxed))
    }

    /// Publishes one tick's values.
    pub fn publish(&self, v: &SignalValues<'_>) {
        self.set(TIME, v.time_s);
        self.set(DEPTH, v.depth_m);
        if let Some(o) = v.observation {
            for i in 0..18 {
                self.set(F_EXT + i, o[i]);
            }
        }
        for i in 0..3 {
            self.set(HOLE_POS + i, v.hole_position[i]);
        }
    }

    /// Trial time [s].
    pub fn time(&self) -> f64 {
        self.get(TIME)
    }

    /// Depth [m].
    pub fn depth(&self) -> f64 {
        self.get(DEPTH)
    }
}

fn indexed(s: &Signals, base: usize, len: usize, i: i64) -> Result<f64, Box<rhai::EvalAltResult>> {
    if i < 0 || i as usize >= len {
        return Err(format!("index {i} out of range 0..{}", len - 1).into());
    }
    Ok(s.get(base + i as usize))
}

/// Registers the signal functions on `engine`.
pub(crate) fn register(engine: &mut Engine, signals: &Arc<Signals>) {
    let s = signals.clone();
    engine.register_fn("time", move || s.get(TIME));
    let s = signals.clone();
    engine.register_fn("depth", move || s.get(DEPTH));
    let s = signals.clone();
    engine.register_fn("f_ext", move |i: i64| indexed(&s, F_EXT, 6, i));
    let s = signals.clone();
    engine.register_fn("f_in", move |i: i64| indexed(&s, F_IN, 6, i));
    let s = signals.clone();
    engine.register_fn("twist", move |i: i64| indexed(&s, TWIST, 6, i));
    let s = signals.clone();
    engine.register_fn("hole_pos", move |i: i64| indexed(&s, HOLE_POS, 3, i));
    let s = signals.clone();
    engine.register_fn("force", move || {
        let (x, y, z) = (s.get(F_EXT), s.get(F_EXT + 1), s.get(F_EXT + 2));
        (x * x + y * y + z * z).sqrt()
    });
    let s = signals.clone();
    engine.register_fn("lateral", move || {
        let (x, y) = (s.get(HOLE_POS), s.get(HOLE_POS + 1));
        (x * x + y * y).sqrt()
    });
}

/// The functions scripts can call, for the reference docs.
pub const SIGNAL_DOCS: &[(&str, &str)] = &[
    ("time()", "trial time [s]"),
    ("depth()", "TCP depth along the nominal hole's axis [m], positive inside"),
    ("lateral()", "TCP distance from the nominal hole's axis [m]"),
    ("hole_pos(i)", "TCP position in the nominal hole frame, i = 0..2 [m]"),
    ("force()", "magnitude of the external force [N]"),
    ("f_ext(i)", "external wrench in the TCP frame, i = 0..5 [N, Nm]"),
    ("f_in(i)", "internal wrench F_in in the TCP frame, i = 0..5 [N, Nm]"),
    ("twist(i)", "TCP twist in the base frame, i = 0..5 [m/s, rad/s]"),
];
