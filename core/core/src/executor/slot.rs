//! A single-writer, lock-free slot (a sequence lock) for handing the latest observation to the
//! policy thread and its latest action back: neither side ever blocks the other.

use std::sync::atomic::{AtomicU32, AtomicU64, Ordering, fence};

/// Holds the latest `N` f32 values.
#[derive(Debug)]
pub struct SeqSlot<const N: usize> {
    seq: AtomicU64,
    data: [AtomicU32; N],
}

impl<const N: usize> Default for SeqSlot<N> {
    fn default() -> Self {
        Self { seq: AtomicU64::new(0), data: std::array::from_fn(|_| AtomicU32::new(0)) }
    }
}

impl<const N: usize> SeqSlot<N> {
    /// Publishes `values`. Only one thread may write a given slot.
    pub fn write(&self, values: &[f32; N]) {
        let s = self.seq.load(Ordering::Relaxed);
        self.seq.store(s.wrapping_add(1), Ordering::Relaxed);
        fence(Ordering::Release);
        for (d, v) in self.data.iter().zip(values) {
            d.store(v.to_bits(), Ordering::Relaxed);
        }
        self.seq.store(s.wrapping_add(2), Ordering::Release);
    }

    /// The latest values and their version (0 = never written), or `None` if a write kept
    /// overlapping the read (after a bounded number of tries, so the reader never spins long).
    pub fn read(&self) -> Option<([f32; N], u64)> {
        for _ in 0..64 {
            let s1 = self.seq.load(Ordering::Acquire);
            if s1 & 1 == 1 {
                std::hint::spin_loop();
                continue;
            }
            let mut out = [0.0f32; N];
            for (o, d) in out.iter_mut().zip(&self.data) {
                *o = f32::from_bits(d.load(Ordering::Relaxed));
            }
            fence(Ordering::Acquire);
            if self.seq.load(Ordering::Relaxed) == s1 {
                return Some((out, s1 / 2));
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    #[test]
    fn readers_never_see_a_torn_write() {
        let slot = Arc::new(SeqSlot::<8>::default());
        let w = slot.clone();
        let writer = std::thread::spawn(move || {
            for i in 0..200_000u32 {
                w.write(&[i as f32; 8]);
            }
        });
        let mut seen = 0;
        while !writer.is_finished() {
            if let Some((v, _)) = slot.read() {
                assert!(v.iter().all(|x| *x == v[0]), "torn read {v:?}");
                seen += 1;
            }
        }
        assert!(writer.join().is_ok());
        assert!(seen > 0);
        assert_eq!(slot.read().map(|(v, n)| (v[0], n)), Some((199_999.0, 200_000)));
    }
}
