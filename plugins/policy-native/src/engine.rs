//! The sampler loop on one or two threads.
//!
//! With two threads the rows of fc1..fc3 are split in half (each core keeps its half of the
//! weights in its own L2). The caller's thread is thread 0; thread 1 is a persistent worker.
//! Per denoising call there are three barriers (after h1, h2, h3); everything else (the action
//! embedding, fc4 and the update of y) is computed by both threads identically, so y never has
//! to be exchanged. The barrier is a pair of monotonic counters, one per thread and cache line:
//! a thread publishes its count and spins until the other's catches up. Between actions the
//! worker spins briefly, then parks.
//!
//! Buffer discipline (why the shared buffers are sound): h1, h2, h3 are written only at a
//! thread's own rows and read whole only after the barrier that follows their writing; a
//! thread writes h_k of call c + 1 only after the barrier that follows the last read of h_k in
//! call c (h1: read in fc2 before barrier 2; h2: read in fc3 before barrier 3; h3: read in fc4
//! before barrier 1 of the next call). Observation and noise are written by thread 0 only
//! while the worker is idle (it has published `done` for the previous action).

use crate::buf::{Aligned, SharedBuf};
use crate::kernels::{self, Isa};
use crate::prepared::Prepared;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;

#[repr(align(128))]
struct Padded(AtomicU64);

struct Shared {
    prep: Prepared,
    isa: Isa,
    h: [SharedBuf; 3],
    obs: SharedBuf,
    noise: SharedBuf,
    start: Padded,
    done: Padded,
    bar: [Padded; 2],
    sleeping: AtomicBool,
    shutdown: AtomicBool,
    failed: AtomicBool,
}

/// The other thread stopped (panicked or shut down) while this one waited for it.
#[derive(Debug)]
pub(crate) struct Aborted;

struct Local {
    obs_pad: Aligned<f32>,
    tmp: Aligned<f32>,
    tmp2: Aligned<f32>,
    xcat: Aligned<f32>,
    u: Aligned<f32>,
    acc: Aligned<f32>,
    c1: Aligned<f32>,
    scratch: Aligned<u32>,
    y: Vec<f32>,
    eps: Vec<f32>,
    pre4: Vec<f32>,
    phase: u64,
    /// Barrier waits of this action that outlasted the spin and yielded.
    yields: u32,
    p0: usize,
    p1: usize,
}

impl Local {
    fn new(p: &Prepared, p0: usize, p1: usize) -> Self {
        Self {
            obs_pad: Aligned::zeros(p.obs_pad),
            tmp: Aligned::zeros(p.e_pad),
            tmp2: Aligned::zeros(p.e_pad),
            xcat: Aligned::zeros((2 * p.e).next_multiple_of(2)),
            u: Aligned::zeros(p.e_pad),
            acc: Aligned::zeros(p.n_pad),
            c1: Aligned::zeros(p.n_pad),
            scratch: Aligned::zeros(p.n_pad.max(2 * p.e_pad).max(p.obs_pad)),
            y: vec![0.0; p.a],
            eps: vec![0.0; p.a],
            pre4: vec![0.0; p.a],
            phase: 0,
            yields: 0,
            p0,
            p1,
        }
    }
}

const BARRIER_SPINS: u32 = 1 << 12;
const IDLE_SPINS: u32 = 1 << 11;

fn barrier(
    sh: &Shared,
    tid: usize,
    phase: &mut u64,
    yields: &mut u32,
    threads: usize,
) -> Result<(), Aborted> {
    if threads == 1 {
        return Ok(());
    }
    *phase += 1;
    sh.bar[tid].0.store(*phase, Ordering::Release);
    let other = &sh.bar[1 - tid].0;
    let mut spins = 0u32;
    while other.load(Ordering::Acquire) < *phase {
        if spins < BARRIER_SPINS {
            spins += 1;
            std::hint::spin_loop();
        } else {
            if sh.shutdown.load(Ordering::Relaxed) || sh.failed.load(Ordering::Relaxed) {
                return Err(Aborted);
            }
            if spins == BARRIER_SPINS {
                *yields += 1;
                spins += 1;
            }
            std::thread::yield_now();
        }
    }
    Ok(())
}

/// One action on thread `tid`, rows `l.p0..l.p1` (in panels). Returns y in model units
/// (normalised space when normalisation is configured) in `l.y`. Thread 0 records every a_tau
/// into `trace` (flat, `a` values per call) when given.
fn run_action(
    sh: &Shared,
    tid: usize,
    threads: usize,
    l: &mut Local,
    mut trace: Option<&mut Vec<f32>>,
) -> Result<(), Aborted> {
    let p = &sh.prep;
    let isa = sh.isa;
    let (r0, r1) = (l.p0 * 16, l.p1 * 16);
    let rows = r1 - r0;
    // SAFETY: observation and noise are written only while the worker is idle (see module docs).
    let (obs, noise) = unsafe { (sh.obs.read(), sh.noise.read()) };

    // Observation embeddings (both, without the -1 that is folded into w1x), then c1.
    let e = p.e;
    for k in 0..2 {
        l.obs_pad.as_mut_slice()[..p.obs_dim].copy_from_slice(&obs[k * p.obs_dim..(k + 1) * p.obs_dim]);
        let panels = p.obs1.panels;
        kernels::gemv(
            isa,
            &p.obs1,
            0,
            panels,
            l.obs_pad.as_slice(),
            l.tmp.as_mut_slice(),
            l.scratch.as_mut_slice(),
        );
        let t = &mut l.tmp.as_mut_slice()[..e];
        for (v, b) in t.iter_mut().zip(&p.obs1_b) {
            *v += b;
        }
        kernels::leaky(isa, t, p.slope);
        kernels::gemv(
            isa,
            &p.obs2,
            0,
            p.obs2.panels,
            l.tmp.as_slice(),
            l.tmp2.as_mut_slice(),
            l.scratch.as_mut_slice(),
        );
        let dst = &mut l.xcat.as_mut_slice()[k * e..(k + 1) * e];
        for ((d, v), b) in dst.iter_mut().zip(&l.tmp2.as_slice()[..e]).zip(&p.obs2_b) {
            *d = v + b;
        }
    }
    kernels::gemv(
        isa,
        &p.w1x,
        l.p0,
        l.p1,
        l.xcat.as_slice(),
        &mut l.c1.as_mut_slice()[r0..r1],
        l.scratch.as_mut_slice(),
    );

    l.y.copy_from_slice(&noise[..p.a]);
    let np = p.n_pad;
    for (c, k) in p.calls.iter().enumerate() {
        let i = k.index;
        // fc1 (with the action embedding folded in).
        kernels::small_linear_t(isa, &p.act1_t, &p.act1_b, &l.y, p.slope, &mut l.u.as_mut_slice()[..e]);
        kernels::gemv(
            isa,
            &p.wc,
            l.p0,
            l.p1,
            l.u.as_slice(),
            &mut l.acc.as_mut_slice()[..rows],
            l.scratch.as_mut_slice(),
        );
        {
            // SAFETY: own rows of h1; no other thread touches them now (module docs).
            let h1 = unsafe { sh.h[0].write(r0, r1) };
            kernels::epi_fc1(
                isa,
                &l.acc.as_slice()[..rows],
                &l.c1.as_slice()[r0..r1],
                &p.tb1[i * np + r0..i * np + r1],
                h1,
            );
        }
        barrier(sh, tid, &mut l.phase, &mut l.yields, threads)?;
        // fc2, fc3.
        for layer in 0..2 {
            {
                // SAFETY: h[layer] is complete and not written until after the next barrier.
                let hin = unsafe { sh.h[layer].read() };
                kernels::gemv(
                    isa,
                    &p.w23[layer],
                    l.p0,
                    l.p1,
                    hin,
                    &mut l.acc.as_mut_slice()[..rows],
                    l.scratch.as_mut_slice(),
                );
                // SAFETY: own rows of h[layer + 1] (module docs).
                let hout = unsafe { sh.h[layer + 1].write(r0, r1) };
                let tb = &p.tb23[layer][i * np + r0..i * np + r1];
                let wy = &p.w23y[layer][r0..];
                kernels::epi_skip(
                    isa,
                    &l.acc.as_slice()[..rows],
                    tb,
                    wy,
                    np,
                    &l.y,
                    &hin[r0..r1],
                    p.inv_div,
                    hout,
                );
            }
            barrier(sh, tid, &mut l.phase, &mut l.yields, threads)?;
        }
        // fc4 and the update of y, on both threads alike.
        // SAFETY: h3 is complete and not written before the next call's second barrier.
        let h3 = unsafe { sh.h[2].read() };
        let a = p.a;
        for o in 0..a {
            let mut s = p.tb4[i * a + o];
            for (w, y) in p.w4y[o * a..(o + 1) * a].iter().zip(&l.y) {
                s += w * y;
            }
            l.pre4[o] = s;
        }
        kernels::dot_rows(isa, &p.w4, np, h3, &l.pre4, &mut l.eps);
        let z = p.noise_off[c].map(|off| &noise[off..off + a]);
        for j in 0..a {
            let zj = z.map_or(0.0, |z| z[j]);
            l.y[j] = k.a * (l.y[j] - l.eps[j] * k.b) + k.s * zj;
        }
        if let Some(t) = trace.as_deref_mut() {
            t.extend_from_slice(&l.y);
        }
    }
    Ok(())
}

/// Runs actions; owns the worker thread when `threads == 2`.
pub(crate) struct Engine {
    shared: Arc<Shared>,
    local: Local,
    threads: usize,
    worker: Option<JoinHandle<()>>,
    generation: u64,
    broken: bool,
    /// Panels of thread 0 when both threads work, and in all.
    split: usize,
    panels: usize,
    /// Two-thread engine running alone on thread 0 (the other core was busy).
    solo_left: u32,
    contended: u32,
    fallbacks: u64,
}

/// Consecutive actions with a barrier wait that had to yield before the engine stops using
/// the second thread, and actions it then runs alone before trying two threads again.
const CONTENDED_LIMIT: u32 = 3;
const SOLO_ACTIONS: u32 = 2000;

/// The engine could not run (its worker is gone).
#[derive(Debug)]
pub(crate) struct EngineBroken;

impl Engine {
    pub fn new(prep: Prepared, isa: Isa, threads: usize) -> Result<Self, std::io::Error> {
        let threads = threads.clamp(1, 2);
        let panels = prep.panels();
        let split = if threads == 2 { panels.div_ceil(2) } else { panels };
        let local = Local::new(&prep, 0, split);
        let shared = Arc::new(Shared {
            h: [SharedBuf::zeros(prep.n_pad), SharedBuf::zeros(prep.n_pad), SharedBuf::zeros(prep.n_pad)],
            obs: SharedBuf::zeros(2 * prep.obs_dim),
            noise: SharedBuf::zeros(prep.noise_len),
            start: Padded(AtomicU64::new(0)),
            done: Padded(AtomicU64::new(0)),
            bar: [Padded(AtomicU64::new(0)), Padded(AtomicU64::new(0))],
            sleeping: AtomicBool::new(false),
            shutdown: AtomicBool::new(false),
            failed: AtomicBool::new(false),
            prep,
            isa,
        });
        let worker = if threads == 2 {
            let sh = Arc::clone(&shared);
            let wl = Local::new(&sh.prep, split, panels);
            Some(std::thread::Builder::new().name("tacdiff-native-1".into()).spawn(move || {
                let sh2 = Arc::clone(&sh);
                let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(move || worker_loop(&sh, wl)));
                if r.is_err() {
                    sh2.failed.store(true, Ordering::SeqCst);
                }
            })?)
        } else {
            None
        };
        Ok(Self {
            shared,
            local,
            threads,
            worker,
            generation: 0,
            broken: false,
            split,
            panels,
            solo_left: 0,
            contended: 0,
            fallbacks: 0,
        })
    }

    pub fn prepared(&self) -> &Prepared {
        &self.shared.prep
    }

    pub fn isa(&self) -> Isa {
        self.shared.isa
    }

    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Times a two-thread engine fell back to one thread because the other core was busy.
    pub fn fallbacks(&self) -> u64 {
        self.fallbacks
    }

    /// Runs one action on `obs` (already normalised) with `noise`; the result (model units) is
    /// left in the returned slice. Allocation-free (the trace must have capacity).
    pub fn run(
        &mut self,
        obs: &[f32],
        noise: &[f32],
        trace: Option<&mut Vec<f32>>,
    ) -> Result<&[f32], EngineBroken> {
        if self.broken || self.shared.failed.load(Ordering::Relaxed) {
            self.broken = true;
            return Err(EngineBroken);
        }
        let sh = &*self.shared;
        let mut waited = 0u32;
        if self.threads == 2 {
            // Wait until the worker has finished the previous action.
            let mut spins = 0u32;
            while sh.done.0.load(Ordering::Acquire) < self.generation {
                if sh.failed.load(Ordering::Relaxed) {
                    self.broken = true;
                    return Err(EngineBroken);
                }
                spins += 1;
                if spins < BARRIER_SPINS {
                    std::hint::spin_loop();
                } else {
                    if spins == BARRIER_SPINS {
                        waited = 1;
                    }
                    std::thread::yield_now();
                }
            }
        }
        // SAFETY: the worker is idle (done == generation), so nobody reads these buffers.
        unsafe {
            sh.obs.write(0, obs.len()).copy_from_slice(obs);
            sh.noise.write(0, noise.len()).copy_from_slice(noise);
        }
        let two = self.threads == 2 && self.solo_left == 0;
        self.local.p1 = if two { self.split } else { self.panels };
        self.local.yields = waited;
        if two {
            self.generation += 1;
            sh.start.0.store(self.generation, Ordering::SeqCst);
            if sh.sleeping.load(Ordering::SeqCst)
                && let Some(w) = &self.worker
            {
                w.thread().unpark();
            }
        }
        if run_action(sh, 0, if two { 2 } else { 1 }, &mut self.local, trace).is_err() {
            self.broken = true;
            return Err(EngineBroken);
        }
        if two {
            // The other core was taken (the barrier had to yield): after a few such actions,
            // run alone for a while rather than wait a scheduler slice at every barrier.
            self.contended = if self.local.yields > 0 { self.contended + 1 } else { 0 };
            if self.contended >= CONTENDED_LIMIT {
                self.solo_left = SOLO_ACTIONS;
                self.contended = 0;
                self.fallbacks += 1;
            }
        } else if self.solo_left > 0 {
            self.solo_left -= 1;
        }
        Ok(&self.local.y)
    }
}

fn worker_loop(sh: &Shared, mut l: Local) {
    let mut seen = 0u64;
    loop {
        // Wait for the next action: spin, then park.
        let mut spins = 0u32;
        loop {
            if sh.shutdown.load(Ordering::Acquire) {
                return;
            }
            if sh.start.0.load(Ordering::Acquire) > seen {
                break;
            }
            if spins < IDLE_SPINS {
                spins += 1;
                std::hint::spin_loop();
            } else {
                sh.sleeping.store(true, Ordering::SeqCst);
                if sh.start.0.load(Ordering::SeqCst) == seen && !sh.shutdown.load(Ordering::SeqCst) {
                    std::thread::park();
                }
                sh.sleeping.store(false, Ordering::SeqCst);
            }
        }
        seen += 1;
        if run_action(sh, 1, 2, &mut l, None).is_err() {
            return;
        }
        sh.done.0.store(seen, Ordering::Release);
    }
}

impl Drop for Engine {
    fn drop(&mut self) {
        self.shared.shutdown.store(true, Ordering::SeqCst);
        if let Some(w) = self.worker.take() {
            w.thread().unpark();
            let _ = w.join();
        }
    }
}
