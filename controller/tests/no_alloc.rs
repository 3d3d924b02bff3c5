//! The controller tick allocates nothing on the heap after construction (a real-time loop on a
//! robot cannot afford the allocator). A counting global allocator watches this thread only.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use cdsim_controller::controller::{
    CdsController, ControlInput, ControllerConfig, Mode, RelativeTarget,
};
use cdsim_controller::{CellVector, Matrix6, Vector6};

struct Counting;

thread_local! {
    static WATCH: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<u64> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if WATCH.with(Cell::get) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

#[test]
fn controller_tick_does_not_allocate() {
    let cell = common::cell();
    // A non-singular start: the shipped hole_z posture of both arms.
    let q0 = CellVector::from_column_slice(&[
        0.02, 0.008, -0.02, 1.73, 0.001, 0.156, -0.001, -0.01, -0.002, 0.01, 1.72, 0.0, 0.156, 0.0,
    ]);
    for mode in [Mode::CdsCms, Mode::CmsOnly, Mode::Fixed] {
        let config = ControllerConfig {
            mode,
            ..Default::default()
        };
        let k0 = cdsim_controller::cms::CmsProfile::default().joint_stiffness(&[800.0, 800.0]);
        let mut c = CdsController::new(cell.clone(), config, &q0, &k0).unwrap();
        let s = c.reference_state();
        let input = ControlInput {
            q_measured: q0,
            object_position: s.t_world_obj.translation.vector,
            relative: RelativeTarget {
                pose: s.t_obj_tool,
                twist: Vector6::zeros(),
            },
            k_desired: Matrix6::from_diagonal(&Vector6::new(300., 300., 1000., 30., 30., 30.)),
            k_desired_rate: Matrix6::zeros(),
        };
        c.tick(&input).unwrap(); // warm-up outside the watch
        WATCH.with(|w| w.set(true));
        for _ in 0..50 {
            std::hint::black_box(c.tick(&input).unwrap());
        }
        WATCH.with(|w| w.set(false));
        assert_eq!(COUNT.with(Cell::get), 0, "{mode:?}: the tick allocated");
    }
}
