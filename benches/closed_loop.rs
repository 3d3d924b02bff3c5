//! The physics: one control tick of the world free and in contact, and whole closed-loop seconds
//! with and without the Rerun recorder at the default 100 Hz (it was ≤ 20 % of the run until the
//! physics got 4× faster; its own cost, ~65 ms per 4 s including a blocking flush every simulated
//! second, is what to watch).
//!
//! History (median, 2-core CI-class x86_64 VM,
//! `cargo bench --bench closed_loop -- --warm-up-time 1 --measurement-time 10`):
//! - 2026-12-13, first version: physics_tick_in_contact 0.93 ms; closed_loop_4s physics 0.90 s,
//!   physics+record_100Hz 1.06 s (+17 %, recorder creation and final flush included).
//! - 2026-12-13, shapes sent as columns: physics_tick_in_contact 0.92 ms; closed_loop_4s physics
//!   1.030 s, physics+record_100Hz 1.070 s (+3.9 %).
//! - 2026-12-16, flat peg (default), chamfered hole (97 block colliders), `-- physics_tick
//!   --measurement-time 5`: physics_tick_free 111 µs, physics_tick_in_contact 1.85 ms (368 solver
//!   contacts on the pressed flat end, against the capsule's 0.92 ms); collision groups (418 → 99
//!   contact pairs at rest, summaries bit-identical): 126 µs and 1.72 ms (−7 % in contact; the
//!   free tick within this VM's run-to-run noise).
//! - 2026-12-16, 1 substep and 0.5 mm prediction distance (the convergence study, README), `--
//!   --measurement-time 5`: physics_tick_free 27.8 µs, physics_tick_in_contact 290 µs,
//!   closed_loop_4s physics 0.276 s, physics+record_100Hz 0.342 s (+24 %: the recorder's cost is
//!   unchanged, the physics' shrank; above the 20 % this bench is meant to hold, not yet fixed).
//! - 2026-12-16, trials, `-- physics_tick --measurement-time 4`, paired with the build before:
//!   `codegen-units = 1` for rapier3d and parry3d 26.5 / 285 µs against 29.7 / 300 µs then 28.6 /
//!   380 µs (noise-sized, not adopted); rapier's `parallel` feature 28.9 / 481 µs against 26.8 /
//!   290 µs (slower, not adopted).
//! - 2026-12-17, the vendored rapier (`vendor/`), paired: four builds (pristine, 0002 alone,
//!   0003 alone, both) run in turn, three rounds, `-- physics_tick --warm-up-time 1
//!   --measurement-time 3`; medians of the rounds, free / in contact: pristine 34.3 / 383 µs,
//!   0002 (inert limit rows) 32.6 / 377 µs, 0003 (leading columns) 29.5 / 367 µs, both 27.7 /
//!   371 µs (free ×0.81; in contact within the rounds' spread, 366–394 µs). Summaries of the
//!   three scenarios bit-identical to the pristine build's (every key but `timing`).
//! - 2026-12-18, `physics.active_contact_distance` (the contact hook, `physics/contacts.rs`),
//!   `-- physics_tick --warm-up-time 1 --measurement-time 3`, both in one run:
//!   physics_tick_in_contact 92.0 µs against physics_tick_in_contact_every_contact 387.8 µs
//!   (226 → 20 solver contacts; 292 pairs, most now skipped before the narrow phase);
//!   physics_tick_free 27.3 µs. `benches/mujoco_twin.py` pairs these with a MuJoCo 4.1.0 twin:
//!   9.7 / 86.8 µs per simulated ms (2.8× free, 1.06× in contact).
//! - 2026-12-18, vendored patch 0004 (one M⁻¹ per multibody per step), five rounds alternating
//!   the builds, `-- physics_tick --warm-up-time 1 --measurement-time 2`, medians: free
//!   28.0 → 28.1 µs, in contact 93.8 → 90.7 µs, every contact 400 → 341 µs. The twin after it
//!   (medians of 7 chunks): 9.8 / 78–80 µs, 2.9× free, 1.1–1.2× in contact.
//! - 2026-12-21, vendored patches 0005 (the mass matrix's structure) and 0006 (lazy LU, mat-vec
//!   by columns), five rounds alternating 0004 / 0005 / 0006, `-- physics_tick --warm-up-time 1
//!   --measurement-time 2`, medians: free 36.2 / 35.7 / 37.1 µs, in contact 127 / 127 / 136 µs,
//!   every contact 458 / 489 / 491 µs: all within this day's spread (free 30–48 µs for one
//!   build), so the paired figure is a whole hole_z run's instructions (`perf stat`, ±0.1 %):
//!   7.73 / 7.59 / 7.54 G. The twin in the same session: free 38.0 against 12.7 µs (3.0×), in
//!   contact 128.9 against 91.3 µs (1.41×); both ~1.3× slower than on 2026-12-18.
//! - 2026-12-21, published robots (`cells`), `-- cell_tick --warm-up-time 1 --measurement-time
//!   3`: free lwr 31.0, panda 52.7, panda_without_meshes 39.4, panda_decomposition 48.4, xarm7
//!   34.1 µs; in contact (a second run) 124.7, 206.8, 196.6, 208.9, 72.0 µs. An hour later,
//!   after the xArm7's new start posture, all in one run: free 24.6, 64.0, 29.6, 53.6, 28.3 µs;
//!   in contact 120.1, 176.9, 161.8, 165.2, 98.7 µs (this VM drifts by 20–30 % in an hour).
//! - 2026-12-22, the NIST board's parts (`parts`), `-- part_tick --warm-up-time 1
//!   --measurement-time 3`, one run: in contact shipped_20mm 143.6, round_4 301.5, ket_16
//!   58.1 µs (97, 97 and 13 block colliders).
//! - 2026-12-23, the contact hook's extents for the narrow phase's pairs only, the inertia
//!   diagonal over leading columns and vendored patch 0011 (forward kinematics skipped when its
//!   inputs did not change), all bit-identical: the binaries before and after alternated six
//!   rounds, `-- physics_tick --warm-up-time 1 --measurement-time 3`, medians: free 46.0 → 33.8
//!   µs, in contact 125.1 → 121.1 µs (this VM's rounds spread 44–90 and 121–239 µs).
//! - 2026-12-23, vendored patches 0012–0014 (the Coriolis term's products by their right
//!   factor, the accelerations' matrix's transposed product on slices, the parent's centripetal
//!   term's derivative), `+cdsim.4`: the binaries before and after alternated six rounds,
//!   `-- 'physics_tick_(free|in_contact)$' --warm-up-time 1 --measurement-time 3`, medians:
//!   free 34.0 → 32.2 µs, in contact 120.2 → 126.0 µs (rounds 116–181 µs after, 119–222
//!   before: noise). Instructions a tick (callgrind of the same benches): free 215.7 k →
//!   197.5 k (−8.4 %), in contact 593.3 k → 575.0 k (−3.1 %).
//! - 2026-12-23, vendored patches 0015 (the generic Jacobians zeroed as one slice) and 0016 (the
//!   broad phase's skin settable; the cell sets 1 mm, was 40 mm), `+cdsim.5`: three rounds
//!   alternating the binaries, `-- '^physics_tick_in_contact$' --warm-up-time 1
//!   --measurement-time 4`, medians: in contact 139.4 / 161.0 / 145.1 → 95.7 / 103.2 / 105.9 µs
//!   (×0.68). Instructions a step, by the difference of a 2 s and an 8 s `--profile-time` under
//!   callgrind (which leaves out the set-up's run, so not comparable with the line above): in
//!   contact 752.8 k → 695.6 k (0015) → 553.1 k (0016; the narrow phase's pairs 292 → 97), free
//!   210.9 k → 208.5 k.
//! - 2026-12-23, vendored patches 0017 (only the generic Jacobians' last-written prefix zeroed)
//!   and 0018 (the mass matrix's fills, copies and products on slices), both bit-identical:
//!   in contact 553.1 k → 527.7 k instructions a step (0017; the same difference of profile
//!   times); a whole hole_z run 5,173,334,296 → 5,156,001,202 (0017) → 5,091,997,567 (0018);
//!   `update_mass_matrix` 35.6 k → 31.5 k per arm and step. `benches/speed_table.py` twice:
//!   free 32.8 / 30.7 µs, in contact 86.5 / 94.3 µs (a VM whose 8 s run read 0.98 / 1.52 s).
//! - 2026-12-23, the workspace built with AVX2 (`.cargo/config.toml`, no FMA: the same numbers).
//!   Five rounds alternating the SSE2 and AVX2 bench binaries, `-- '^physics_tick_(free|in_contact)$'
//!   --warm-up-time 1 --measurement-time 2`, medians: free 18.80 → 18.14 µs (−3.5 %), in contact
//!   54.2 → 48.4 µs (−11 %).

use cdsim::interface::plant::{ContactReading, Plant};
use cdsim::physics::PhysicsPlant;
use cdsim::record::{Recorder, RecorderOptions};
use cdsim::run::{PaperController, Run};
use criterion::{BatchSize, Criterion, criterion_group, criterion_main};

/// The first 4 s of the hole_z scenario: the hold phase, CDS at work.
fn hold_phase() -> (Run, PhysicsPlant, PaperController) {
    let s = cdsim_suite::edit(
        &cdsim_suite::load("hole_z"),
        &[("task.duration", 4.0.into())],
    );
    let run = Run::new(&s, None).unwrap();
    let p = plant(&run);
    (run, p, PaperController::new(&s, None).unwrap())
}

fn plant(run: &Run) -> PhysicsPlant {
    PhysicsPlant::new(&run.scenario, &run.cell, &run.q0).unwrap()
}

/// hole_z run until the peg presses on the hole's bottom, and the controller's last command.
fn pressed_world(
    every_contact: bool,
) -> (
    PhysicsPlant,
    cdsim_controller::CellVector,
    cdsim_controller::CellVector,
) {
    pressed(&cdsim_suite::load("hole_z"), every_contact)
}

/// `s` run until the peg presses on the hole's bottom, and the controller's last command.
fn pressed(
    s: &cdsim::Scenario,
    every_contact: bool,
) -> (
    PhysicsPlant,
    cdsim_controller::CellVector,
    cdsim_controller::CellVector,
) {
    let s = s.clone();
    let mut edits = vec![
        ("task.depth", (s.spec().hole.depth + 0.003).into()),
        ("task.misalignment_offset", cdsim_suite::array(&[0.0; 2])),
        ("task.misalignment_tilt", cdsim_suite::array(&[0.0; 2])),
    ];
    if every_contact {
        let all = s.spec().physics.prediction_distance;
        edits.push(("physics.active_contact_distance", all.into()));
    }
    let s = cdsim_suite::edit(&s, &edits);
    let mut run = Run::new(&s, None).unwrap();
    let mut p = plant(&run);
    let mut controller = PaperController::new(&s, None).unwrap();
    run.execute(&mut p, &mut controller, &mut []);
    let q = *controller.cds().q_ref();
    let k = controller.cds().k_joint();
    (p, q, k)
}

fn bench(c: &mut Criterion) {
    // The arms holding their start posture, the peg 60 mm out of the hole: no contacts.
    // Each world is built the first time its bench runs, so a filtered run (`-- physics_tick_free`)
    // neither waits for nor profiles the others' set-up.
    let mut free = None;
    let mut reading = ContactReading::default();
    c.bench_function("physics_tick_free", |b| {
        let (p, q0, k0) = free.get_or_insert_with(|| {
            let run = Run::new(&cdsim_suite::load("hole_z"), None).unwrap();
            (plant(&run), run.q0, run.k_joint0)
        });
        b.iter(|| {
            p.world.set_impedance(q0, k0);
            p.world.advance(1e-3, &mut reading).unwrap()
        })
    });

    // A world pressed into the hole's bottom: contacts active every step; and the same with
    // every contact within the prediction distance sent to the solver (rapier's own rule, what
    // `physics.active_contact_distance` prunes), paired in one run.
    for (name, every_contact) in [
        ("physics_tick_in_contact", false),
        ("physics_tick_in_contact_every_contact", true),
    ] {
        let mut pressed = None;
        c.bench_function(name, |b| {
            let (p, q, k) = pressed.get_or_insert_with(|| pressed_world(every_contact));
            b.iter(|| {
                p.world.set_impedance(q, k);
                p.world.advance(1e-3, &mut reading).unwrap()
            })
        });
    }

    let mut g = c.benchmark_group("closed_loop_4s");
    g.sample_size(10);
    g.bench_function("physics", |b| {
        b.iter_batched(
            hold_phase,
            |(mut run, mut p, mut c)| run.execute(&mut p, &mut c, &mut []),
            BatchSize::PerIteration,
        )
    });
    let dir = tempfile::tempdir().unwrap();
    g.bench_function("physics+record_100Hz", |b| {
        b.iter_batched(
            hold_phase,
            |(mut run, mut p, mut c)| {
                let mut rec = Recorder::create(
                    &dir.path().join("bench.rrd"),
                    &run.scenario,
                    1000.0,
                    run.k_desired,
                    RecorderOptions::default(),
                )
                .unwrap();
                let s = run.execute(&mut p as &mut dyn Plant, &mut c, &mut [&mut rec]);
                rec.finish(&s).unwrap();
                s
            },
            BatchSize::PerIteration,
        )
    });
    g.finish();
}

/// The cells of published robots beside the LWR's, free and pressed into the hole's bottom, in
/// one run: the Panda's 9 hulls (plus 8 primitive boxes of the fingers), the same Panda without
/// its meshes (what the cell simulated before it read them), as V-HACD decompositions (65
/// pieces), and the xArm7's 8 hulls (4003 vertices).
fn cells(c: &mut Criterion) {
    let hollow = |s: cdsim::Scenario| {
        let mut s = s;
        for arm in &mut s.arms {
            std::sync::Arc::make_mut(arm).meshes.clear();
        }
        s
    };
    let decomposed = |s: cdsim::Scenario| {
        cdsim_suite::edit(
            &s,
            &[
                ("arm_a.collision", "decomposition".into()),
                ("arm_b.collision", "decomposition".into()),
            ],
        )
    };
    // Loaded up front: a cell's load is 0.02 s from the mesh cache (the first V-HACD, ~5 s).
    let cells: Vec<(&str, cdsim::Scenario)> = vec![
        ("lwr", cdsim_suite::load("hole_z")),
        ("panda", cdsim_suite::load("panda_hole_z")),
        (
            "panda_without_meshes",
            hollow(cdsim_suite::load("panda_hole_z")),
        ),
        (
            "panda_decomposition",
            decomposed(cdsim_suite::load("panda_hole_z")),
        ),
        ("xarm7", cdsim_suite::load("xarm7_hole_z")),
    ];
    let mut reading = ContactReading::default();
    let mut g = c.benchmark_group("cell_tick_free");
    for (name, scenario) in &cells {
        let mut free = None;
        g.bench_function(*name, |b| {
            let (p, q0, k0) = free.get_or_insert_with(|| {
                let run = Run::new(scenario, None).unwrap();
                (plant(&run), run.q0, run.k_joint0)
            });
            b.iter(|| {
                p.world.set_impedance(q0, k0);
                p.world.advance(1e-3, &mut reading).unwrap()
            })
        });
    }
    g.finish();
    let mut g = c.benchmark_group("cell_tick_in_contact");
    for (name, scenario) in &cells {
        let mut world = None;
        g.bench_function(*name, |b| {
            let (p, q, k) = world.get_or_insert_with(|| pressed(scenario, false));
            b.iter(|| {
                p.world.set_impedance(q, k);
                p.world.advance(1e-3, &mut reading).unwrap()
            })
        });
    }
    g.finish();
}

/// The NIST task board's parts pressed into their holes' bottoms beside the shipped Ø 20 mm part,
/// in one run: the Ø 3.988 mm pin (32 wall segments at 0.112 mm clearance, 454 Hz contacts) and
/// the 16 × 10 mm KET pin (four walls, a rounded cuboid). The contact counts of each are printed.
fn parts(c: &mut Criterion) {
    let parts = [
        ("shipped_20mm", "hole_z"),
        ("round_4", "nist/round_4_z"),
        ("ket_16", "nist/ket_16_z"),
    ];
    let mut reading = ContactReading::default();
    let mut g = c.benchmark_group("part_tick_in_contact");
    for (name, scenario) in parts {
        let mut world = None;
        g.bench_function(name, |b| {
            let (p, q, k) = world.get_or_insert_with(|| {
                let w = pressed(&cdsim_suite::load(scenario), false);
                let (mut p, q, k) = w;
                p.world.set_impedance(&q, &k);
                p.world.advance(1e-3, &mut reading).unwrap();
                eprintln!(
                    "{name}: {} solver contacts with an impulse on the peg, {} block colliders",
                    reading.points.len(),
                    cdsim::scenario::scene::hole_pieces(
                        &cdsim_suite::load(scenario).spec().peg,
                        &cdsim_suite::load(scenario).spec().hole,
                        2
                    )
                    .len()
                );
                (p, q, k)
            });
            b.iter(|| {
                p.world.set_impedance(q, k);
                p.world.advance(1e-3, &mut reading).unwrap()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench, cells, parts);
criterion_main!(benches);
