//! `act` allocates nothing once the policy is built (every variant, trace on).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use tacdiff_core::policy::Policy;
use tacdiff_diffusion_model::{Model, ModelConfig};
use tacdiff_policy_native::{NativeOptions, NativePolicy, Precision};

struct Counting;

static ALLOCS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator, only counting.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn act_does_not_allocate() {
    let m = Model::random(&ModelConfig::with_hidden(128), 1).expect("model");
    for precision in [Precision::F32, Precision::F16, Precision::Bf16, Precision::Int8] {
        for threads in [1, 2] {
            for trace in [false, true] {
                let opts = NativeOptions { threads, precision, trace, ..NativeOptions::default() };
                let mut p = NativePolicy::from_model(&m, opts).expect("native");
                let x = [0.3f32; 36];
                p.act(&x).expect("warm-up");
                let before = ALLOCS.load(Ordering::SeqCst);
                for _ in 0..5 {
                    p.act(&x).expect("act");
                }
                let after = ALLOCS.load(Ordering::SeqCst);
                assert_eq!(after - before, 0, "{precision:?} {threads} threads trace {trace}: allocated");
            }
        }
    }
}
