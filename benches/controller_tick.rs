//! One controller tick (kinematics, Eq. 3, task priority Eq. 11–12, Eq. 4–10 stiffness update) at
//! the start of the shipped hole_z scenario, per mode.
//!
//! History (median of criterion's estimate, 2-core CI-class x86_64 VM,
//! `cargo bench --bench controller_tick -- --warm-up-time 1 --measurement-time 3`):
//! - 2026-12-13, first version: cds_cms 28.5 µs, cms_only 28.9 µs, fixed 17.4 µs.
//! - 2026-12-16, null space from a Householder QR of [J₁; J_R]ᵀ instead of the eigenvectors of
//!   the 14×14 JᵀJ (11.7 → 3.1 µs of the tick), the measured pose by forward kinematics alone:
//!   cds_cms 15.7 µs, cms_only 14.3 µs, fixed 7.9 µs. A basis of the same subspace: hole_z's
//!   summary moved by ≤ 1e-8 relative in e_K, k_cms and joint excursion; `cdsim check` passes.
//! - 2026-12-16, `cms_only` no longer builds the 5 γ columns of J_y it discards (its summaries
//!   bit-identical): two runs, cds_cms 17.2 / 18.1 µs, cms_only 15.5 / 14.5 µs, fixed 7.7 / 8.6 µs
//!   (this VM ran ~10 % slower than an hour before; compare within a run).
//! - 2026-12-16, no eigen-decompositions in the tick (the rcond guard of Eq. 3's inverse is the
//!   Frobenius one from the Cholesky inverse, the stiffness condition a Cholesky-pivot lower
//!   bound), J̇_R along each of the 6 directions it is needed in (`RelativeJacobianRate`) instead
//!   of 14 partials, Ĵ₂ without the 14×14 projector, the null basis by reflecting 5 columns
//!   instead of 14, P3 as G·diag·Gᵀ: three clean runs cds_cms 9.89 / 9.58 / 10.05 µs, cms_only
//!   8.5 / 7.3 / 9.6 µs, fixed 4.9 / 5.8 / 5.4 µs (a noisy run: 16.2). hole_x/y/z summaries
//!   moved ≤ 2e-9 relative outside contact, ≤ 5.5e-4 in hole_y's contact means.
//! - 2026-12-22, a slow day of this VM (its physics ticks 1.4× those of 2026-12-18):
//!   `controller_tick/cds_cms` 19.1–19.9 µs; `controller_tick_in_loop/cds_cms` (one controller
//!   ticked along the task, warm) 17.0–17.4 µs. perf of the latter, self time:
//!   `RelativeJacobianRate::along` 14 %, `null_space` 12 %, nalgebra's dynamic products 13 %,
//!   `forward` 6 %, `prioritized_velocity` 5 %, `point_jacobian_rate` 5 %, `motion_rate` 4 %,
//!   the triangular solves 5 %, `stiffness_jacobian` 4 %, `sincos` 3 %.
//! - 2026-12-23, Eq. 9's vec{K_c S K_c} and P3's vec{G diag Gᵀ} as their upper triangles only
//!   (`symvec::sym_vec_of_product`, each sum in nalgebra's order: summaries bit-identical): the
//!   tick 769.3 M → 751.1 M instructions over a hole_z run (−2.4 %, callgrind); five rounds
//!   alternating the binaries, `-- cds_cms --warm-up-time 1 --measurement-time 2`, medians:
//!   `controller_tick/cds_cms` 18.8 → 18.6 µs, `controller_tick_in_loop/cds_cms` 17.7 → 17.1 µs.
//! - 2026-12-23, three bit-identical changes (summaries of hole_z and hole_x in three modes the
//!   same; `controller/tests/dual_arm.rs` compares `along` with its matrix form to the bit):
//!   `RelativeJacobianRate::along` by column cross products with its −[ω_A]× J_R term written
//!   out in the order nalgebra's `gemm` summed it (`along` 4.15 k → 2.73 k instructions a call);
//!   `cds::MotionRate`, the transposes and −K_c that each of the six −K_c[P + Pᵀ]K_c formed
//!   again, made once for the five γ columns (Eq. 10's task term as its upper triangle); the
//!   measured pose by `SerialChain::tip_pose`, without the joint frames and axes. The tick over
//!   a hole_z run 752.9 M → 686.6 M → 662.9 M → 653.9 M instructions (94.1 k → 81.7 k a tick,
//!   −13.1 %), the whole run 5.091 → 4.994 G. Five rounds alternating the binaries, `-- cds_cms
//!   --warm-up-time 1 --measurement-time 2`, medians: `controller_tick/cds_cms` 12.61 → 11.21
//!   µs, `controller_tick_in_loop/cds_cms` 11.35 → 10.02 µs (a VM that was quiet, then not).
//! - 2026-12-23, the workspace built with AVX2 (`.cargo/config.toml`; no FMA, so the same
//!   numbers: the 27 shipped scenarios' summaries byte for byte, `cdsim check` of all 81 pinned
//!   runs). Five rounds alternating the SSE2 and AVX2 bench binaries, `-- cds_cms --warm-up-time 1
//!   --measurement-time 2`, medians: `controller_tick/cds_cms` 10.77 → 9.35 µs (−13 %),
//!   `controller_tick_in_loop/cds_cms` 9.94 → 8.82 µs (−11 %).

use cdsim::run::{PaperController, Run};
use cdsim_controller::Matrix6;
use cdsim_controller::controller::{ControlInput, Mode};
use criterion::{BatchSize, Criterion, criterion_group, criterion_main};

fn tick(c: &mut Criterion) {
    for mode in [Mode::CdsCms, Mode::CmsOnly, Mode::Fixed] {
        let s = cdsim_suite::load("hole_z");
        let run = Run::new(&s, Some(mode)).unwrap();
        let controller = PaperController::new(&s, Some(mode)).unwrap().cds().clone();
        let input = ControlInput {
            q_measured: *controller.q_ref(),
            object_position: run.object_position,
            relative: run.trajectory.sample(0.0),
            k_desired: run.k_desired,
            k_desired_rate: Matrix6::zeros(),
        };
        c.bench_function(&format!("controller_tick/{}", mode.name()), |b| {
            // A fresh copy per iteration (untimed), so every tick starts from the same state.
            b.iter_batched(
                || controller.clone(),
                |mut fresh| fresh.tick(&input).unwrap(),
                BatchSize::SmallInput,
            )
        });
    }
}

/// The tick as the run loop sees it: one controller ticked along the task's trajectory, each
/// tick measuring the joints where the last command put them (the kinematic plant), warm in the
/// cache; started again from its start state at the trajectory's end. `controller_tick` above
/// starts every tick from a fresh copy, whose cold heap buffers cost it about as much again.
fn tick_in_loop(c: &mut Criterion) {
    let mode = Mode::CdsCms;
    let s = cdsim_suite::load("hole_z");
    let run = Run::new(&s, Some(mode)).unwrap();
    let start = PaperController::new(&s, Some(mode)).unwrap().cds().clone();
    c.bench_function(&format!("controller_tick_in_loop/{}", mode.name()), |b| {
        let (mut controller, mut q, mut k) = (start.clone(), *start.q_ref(), 0u64);
        b.iter(|| {
            if k == run.steps {
                (controller, q, k) = (start.clone(), *start.q_ref(), 0);
            }
            let input = ControlInput {
                q_measured: q,
                object_position: run.object_position,
                relative: run.trajectory.sample(k as f64 * run.dt()),
                k_desired: run.k_desired,
                k_desired_rate: Matrix6::zeros(),
            };
            let out = controller.tick(&input).unwrap();
            (q, k) = (out.q_cmd, k + 1);
            out
        })
    });
}

criterion_group!(benches, tick, tick_in_loop);
criterion_main!(benches);
