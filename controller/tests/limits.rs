//! Footnote 4's joint-limit rules, on hand-made bounds.

use cdsim_controller::CellVector;
use cdsim_controller::limits::{JointBounds, avoidance_push, null_step_share, task_speed_scale};

fn bounds() -> JointBounds {
    JointBounds {
        lower: CellVector::repeat(-1.0),
        upper: CellVector::repeat(1.0),
        speed: CellVector::repeat(0.5),
    }
}

#[test]
fn the_avoidance_push_grows_linearly_inside_the_margin_and_is_zero_outside() {
    let b = bounds();
    let mut q = CellVector::zeros();
    q[0] = 0.9; // 0.1 from the upper limit, half the 0.2 margin
    q[1] = -1.0; // at the lower limit
    q[2] = 0.7; // outside the margin
    let push = avoidance_push(&q, &b, 0.2, 0.5);
    assert!((push[0] + 0.25).abs() < 1e-12, "{}", push[0]);
    assert!((push[1] - 0.5).abs() < 1e-12, "{}", push[1]);
    assert_eq!(push[2], 0.0);
}

#[test]
fn tasks_over_the_speed_cap_are_slowed_by_one_common_factor() {
    let b = bounds();
    let mut v = CellVector::zeros();
    v[3] = 2.0;
    v[4] = -0.25;
    assert!((task_speed_scale(&v, &b) - 0.25).abs() < 1e-12);
    assert_eq!(task_speed_scale(&(v * 0.1), &b), 1.0);
}

#[test]
fn the_null_step_is_cut_so_no_joint_leaves_its_limits_or_exceeds_its_cap() {
    let b = bounds();
    let dt = 1e-3;
    let mut q = CellVector::zeros();
    q[0] = 1.0 - 1e-4; // 1e-4 rad from the upper limit: at most 0.1 rad/s for one period
    let task = CellVector::zeros();
    let mut null = CellVector::zeros();
    null[0] = 0.4;
    null[5] = 0.2;
    let s = null_step_share(&q, &task, &null, &b, dt);
    assert!(s.position_bound);
    assert!((s.share - 0.25).abs() < 1e-9, "{}", s.share);
    let q_next = q + (task + null * s.share) * dt;
    assert!(q_next[0] <= 1.0 + 1e-12);
    // A speed cap alone cuts it without flagging a position limit.
    let mut fast = CellVector::zeros();
    fast[5] = 2.0;
    let s = null_step_share(&CellVector::zeros(), &task, &fast, &b, dt);
    assert!(!s.position_bound && (s.share - 0.25).abs() < 1e-12);
}
