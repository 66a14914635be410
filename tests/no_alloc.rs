//! A control step allocates nothing once the pipeline is built (the hot path of a 1 kHz
//! loop must not touch the heap).

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use arm8r::{ControlInput, Obstacle, ParamValue, Params, Pipeline};
use common::{default_arm, with};
use nalgebra::Vector2;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn pipeline_step_does_not_allocate() {
    let arm = default_arm();
    // Obstacles in range of the start pose, so the avoidance path runs too.
    let obstacles = [
        Obstacle::point(-0.8, 1.5, 0.3),
        Obstacle::disc(0.2, 1.2, 0.1, 0.3),
    ];
    for controller in ["tprr", "tprr_sr", "apf", "qp"] {
        for method in ["exact", "sampled"] {
            let p = with(
                Params::new(),
                &[
                    ("controller", ParamValue::String(controller.into())),
                    ("closest_point", ParamValue::String(method.into())),
                ],
            );
            let mut pipeline = Pipeline::new(&arm, &p.settings().pipeline).unwrap();
            let mut q = p.settings().initial_positions.clone();
            let mut qdot = vec![0.0; 8];
            let before = ALLOCATIONS.with(|c| c.get());
            let mut active = 0;
            for _ in 0..50 {
                let input = ControlInput {
                    q: &q,
                    goal: Vector2::new(3.0, 1.0),
                    obstacles: &obstacles,
                    dt: 0.05,
                };
                let r = pipeline.step(&input, &mut qdot);
                active += usize::from(r.avoidance_active);
                for (qi, v) in q.iter_mut().zip(&qdot) {
                    *qi += v * 0.05;
                }
            }
            let after = ALLOCATIONS.with(|c| c.get());
            assert_eq!(after - before, 0, "{controller}/{method} allocated");
            assert!(
                active > 0,
                "{controller}/{method}: the avoidance path was exercised"
            );
        }
    }
}
