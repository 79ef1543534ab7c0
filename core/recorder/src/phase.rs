//! An episode's phases: the runs of equal `phase` labels (else primitive names) that the plots
//! shade, each with a colour slot.

use crate::read::EpisodeFrames;

/// A contiguous run of one phase.
#[derive(Clone, Debug, PartialEq)]
pub struct Phase {
    /// Its label.
    pub label: String,
    /// Start [s].
    pub start_s: f64,
    /// End [s].
    pub end_s: f64,
    /// Colour slot (same label, same slot).
    pub slot: usize,
}

/// The runs of equal phase labels (the `phase` column, else the primitive's), with a colour slot
/// per distinct label.
pub fn phases(f: &EpisodeFrames) -> (Vec<Phase>, Vec<String>) {
    let mut labels: Vec<String> = Vec::new();
    let mut out: Vec<Phase> = Vec::new();
    let dt = if f.time_s.len() > 1 { f64::from(f.time_s[1] - f.time_s[0]) } else { 1e-3 };
    let names = if f.phase.len() == f.time_s.len() { &f.phase } else { &f.primitive };
    for (t, p) in f.time_s.iter().zip(names) {
        let t = f64::from(*t);
        match out.last_mut() {
            Some(last) if &last.label == p => last.end_s = t + dt,
            _ => {
                let slot = labels.iter().position(|l| l == p).unwrap_or_else(|| {
                    labels.push(p.clone());
                    labels.len() - 1
                });
                out.push(Phase { label: p.clone(), start_s: t, end_s: t + dt, slot });
            }
        }
    }
    (out, labels)
}
