//! `read` and `write` do not allocate (counted by a global allocator; one test in this binary).
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use tacdiff_core::driver::RobotDriver;
use tacdiff_core::robot::{RobotModel, RobotState};
use tacdiff_driver_mujoco::testkit::{Impedance, impedance_torque};

struct Counting;
static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn read_and_write_do_not_allocate_in_contact() {
    for name in OBJECTS {
        let obj = object(name);
        let mut d = driver_at(name, &in_hole(0.0, 0.0, 0.001));
        let mut s = RobotState::default();
        let mut m = RobotModel::default();
        d.read(&mut s, &mut m).unwrap();
        let hole = *d.true_hole();
        let mut imp = Impedance::new(hole * nalgebra::Translation3::new(0.0, 0.0, obj.hole_depth_m), s.q)
            .with_axis_stiffness(0.0);
        imp.feed_forward_tcp[0] = 3.0;
        imp.feed_forward_tcp[2] = 10.0;
        ALLOCS.store(0, Ordering::SeqCst);
        COUNTING.store(true, Ordering::SeqCst);
        for _ in 0..300 {
            d.read(&mut s, &mut m).unwrap();
            let tau = impedance_torque(&imp, &s, &m);
            d.write(&tau).unwrap();
        }
        COUNTING.store(false, Ordering::SeqCst);
        let n = ALLOCS.load(Ordering::SeqCst);
        assert_eq!(n, 0, "{name}: {n} allocations in 300 ticks");
        assert!(d.insertion_depth() > 0.002, "{name}: the run should be in contact");
    }
}
