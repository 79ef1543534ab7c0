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
            for (i, x) in o.iter().enumerate() {
                self.set(F_EXT + i, *x);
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

/// A signal a condition reads as a variable.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum SignalVar {
    Index(usize),
    Force,
    Lateral,
}

/// Variables conditions can use; `f_ext(2)` in a condition is rewritten to `f_ext_2` and so on,
/// because a Rhai variable read does not allocate while a function call does (Rhai rebuilds its
/// call cache on every evaluation).
pub(crate) fn variable(name: &str) -> Option<SignalVar> {
    let indexed = |prefix: &str, base: usize, len: usize| {
        name.strip_prefix(prefix)
            .and_then(|d| d.parse::<usize>().ok())
            .filter(|i| *i < len)
            .map(|i| SignalVar::Index(base + i))
    };
    match name {
        "time" => Some(SignalVar::Index(TIME)),
        "depth" => Some(SignalVar::Index(DEPTH)),
        "force" => Some(SignalVar::Force),
        "lateral" => Some(SignalVar::Lateral),
        _ => indexed("f_ext_", F_EXT, 6)
            .or_else(|| indexed("f_in_", F_IN, 6))
            .or_else(|| indexed("twist_", TWIST, 6))
            .or_else(|| indexed("hole_pos_", HOLE_POS, 3)),
    }
}

impl Signals {
    /// The value of a condition variable.
    pub(crate) fn read(&self, v: SignalVar) -> f64 {
        match v {
            SignalVar::Index(i) => self.get(i),
            SignalVar::Force => {
                let (x, y, z) = (self.get(F_EXT), self.get(F_EXT + 1), self.get(F_EXT + 2));
                (x * x + y * y + z * z).sqrt()
            }
            SignalVar::Lateral => {
                let (x, y) = (self.get(HOLE_POS), self.get(HOLE_POS + 1));
                (x * x + y * y).sqrt()
            }
        }
    }
}

/// Rewrites the zero-argument and literal-index signal calls of an expression into variables:
/// `depth()` -> `depth`, `f_ext(2)` -> `f_ext_2`. Returns the new text and the variables used.
pub(crate) fn rewrite_calls(src: &str) -> (String, Vec<(String, SignalVar)>) {
    let bytes = src.as_bytes();
    let mut out = String::with_capacity(src.len());
    let mut used: Vec<(String, SignalVar)> = Vec::new();
    let mut i = 0;
    let ident = |c: u8| c.is_ascii_alphanumeric() || c == b'_';
    while i < bytes.len() {
        if bytes[i] == b'"' || bytes[i] == b'\'' || bytes[i] == b'`' {
            // Copy string literals untouched.
            let q = bytes[i];
            let start = i;
            i += 1;
            while i < bytes.len() && bytes[i] != q {
                i += if bytes[i] == b'\\' { 2 } else { 1 };
            }
            i = (i + 1).min(bytes.len());
            out.push_str(&src[start..i]);
        } else if ident(bytes[i]) && (i == 0 || !ident(bytes[i - 1])) {
            let start = i;
            while i < bytes.len() && ident(bytes[i]) {
                i += 1;
            }
            let word = &src[start..i];
            // `word(` `digits` `)` or `word()`.
            let rest = &src[i..];
            let call = rest.strip_prefix('(').and_then(|r| r.find(')').map(|j| (&r[..j], j + 2)));
            let var = match call {
                Some(("", len)) => variable(word).map(|v| (word.to_string(), v, len)),
                Some((arg, len))
                    if arg.trim().chars().all(|c| c.is_ascii_digit()) && !arg.trim().is_empty() =>
                {
                    let name = format!("{word}_{}", arg.trim());
                    variable(&name).map(|v| (name, v, len))
                }
                _ => variable(word).map(|v| (word.to_string(), v, 0)),
            };
            match var {
                Some((name, v, len)) => {
                    out.push_str(&name);
                    i += len;
                    if !used.iter().any(|(n, _)| *n == name) {
                        used.push((name, v));
                    }
                }
                None => out.push_str(word),
            }
        } else {
            let ch = src[i..].chars().next().unwrap_or(' ');
            out.push(ch);
            i += ch.len_utf8();
        }
    }
    (out, used)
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
