//! The joint-impedance command realised by the physics, measured on the arms at rest: a
//! feed-forward torque deflects a spring by τ/k, and a commanded damping ratio is the one a
//! released joint decays with.
//!
//! Statics: gravity is compensated exactly and K_J is diagonal, so a torque τ on joint j alone
//! is held by joint j's spring alone, at Δq_j = τ/k_j, every other joint where it was.
//! Dynamics: with the other joints 50× stiffer, joint j is a mass–spring–damper of inertia
//! m_jj (the diagonal of the joint-space inertia, which the plant's damping d = 2ζ√(k m_jj)
//! uses); a step of its rest angle overshoots by exp(−πζ/√(1 − ζ²)), so the first overshoot
//! gives ζ back.

use cdsim::interface::observer::TickOutput;
use cdsim::run::{PlantKind, RunJob, Sample, Tick};
use cdsim_controller::CellVector;
use cdsim_controller::interface::{Controller, JointCommand, Measurement};

/// Holds the start posture; joint `joint` gets its own stiffness, a feed-forward torque and a
/// rest-angle step, and every joint the damping ratio `zeta`.
struct Probe {
    q0: Option<CellVector>,
    joint: usize,
    k_joint: f64,
    k_others: f64,
    tau: f64,
    step: f64,
    zeta: Option<f64>,
}

impl Controller for Probe {
    fn name(&self) -> &str {
        "probe"
    }

    fn tick(&mut self, m: &Measurement) -> cdsim_controller::Result<JointCommand> {
        let q0 = *self.q0.get_or_insert(m.q);
        let mut k = CellVector::repeat(self.k_others);
        k[self.joint] = self.k_joint;
        let mut cmd = JointCommand::hold(q0, k);
        cmd.q_cmd[self.joint] += self.step;
        cmd.tau_ff[self.joint] = self.tau;
        cmd.damping_ratio = self.zeta.map(CellVector::repeat);
        Ok(cmd)
    }
}

/// Joint `probe.joint`'s angle less its start, every tick, over `seconds` of hole_z (the peg far
/// from the hole).
fn response(probe: Probe, seconds: f64) -> (Vec<f64>, CellVector) {
    let s = cdsim_suite::edit(
        &cdsim_suite::load("hole_z"),
        &[("task.duration", seconds.into())],
    );
    let (j, step) = (probe.joint, probe.step);
    let mut q0: Option<CellVector> = None;
    let mut trace = Vec::new();
    let mut last = CellVector::zeros();
    let mut watch = |_: &Tick, out: &TickOutput, sample: &Sample| -> cdsim::Result<()> {
        // The start: the held posture, the command less its step.
        let start = *q0.get_or_insert_with(|| {
            let mut q = out.command.q_cmd;
            q[j] -= step;
            q
        });
        trace.push(sample.q[j] - start[j]);
        last = sample.q - start;
        Ok(())
    };
    let summary = RunJob::new(PlantKind::Physics)
        .controller(probe)
        .observer(&mut watch)
        .execute(&s)
        .unwrap();
    assert!(summary.stop.completed(), "{:?}", summary.stop);
    (trace, last)
}

#[test]
fn a_feed_forward_torque_deflects_a_joint_by_tau_over_k() {
    // Arm A's elbow (joint 4), k = 200 N·m/rad, τ = 2 N·m: 10 mrad.
    let (j, k, tau) = (3, 200.0, 2.0);
    let probe = Probe {
        q0: None,
        joint: j,
        k_joint: k,
        k_others: 2000.0,
        tau,
        step: 0.0,
        zeta: None,
    };
    let (_, dq) = response(probe, 2.0);
    let expected = tau / k;
    eprintln!(
        "joint {}: Δq = {:.6} rad, τ/k = {expected:.6} rad ({:+.3} %); largest other joint {:.2e} rad",
        j + 1,
        dq[j],
        100.0 * (dq[j] / expected - 1.0),
        (0..14)
            .filter(|&i| i != j)
            .map(|i| dq[i].abs())
            .fold(0.0, f64::max)
    );
    assert!(
        (dq[j] / expected - 1.0).abs() < 0.02,
        "{} vs {expected}",
        dq[j]
    );
}

#[test]
fn a_commanded_damping_ratio_is_the_one_a_released_joint_decays_with() {
    for zeta in [0.3, 0.5] {
        let step = 0.02;
        let probe = Probe {
            q0: None,
            joint: 3,
            k_joint: 100.0,
            k_others: 5000.0,
            tau: 0.0,
            step,
            zeta: Some(zeta),
        };
        let (trace, _) = response(probe, 1.5);
        let peak = trace.iter().copied().fold(f64::MIN, f64::max);
        let overshoot = peak / step - 1.0;
        let l = -overshoot.ln();
        let measured = l / (std::f64::consts::PI.powi(2) + l * l).sqrt();
        eprintln!(
            "ζ commanded {zeta}: overshoot {:.2} %, ζ measured {measured:.4} ({:+.2} %)",
            100.0 * overshoot,
            100.0 * (measured / zeta - 1.0)
        );
        assert!(
            (measured / zeta - 1.0).abs() < 0.05,
            "ζ {zeta}: measured {measured}"
        );
        // The command's ratio, not the scenario's 0.7, is what acts.
        assert!((measured - 0.7).abs() > 0.1);
    }
}

/// A controller that commands NaN at one joint after a few ticks.
struct Broken(u32);

impl Controller for Broken {
    fn name(&self) -> &str {
        "broken"
    }

    fn tick(&mut self, m: &Measurement) -> cdsim_controller::Result<JointCommand> {
        self.0 += 1;
        let mut cmd = JointCommand::hold(m.q, CellVector::repeat(100.0));
        if self.0 > 5 {
            cmd.k_joint[9] = f64::NAN;
        }
        Ok(cmd)
    }
}

#[test]
fn a_bad_command_ends_the_run_naming_the_joint_the_time_and_the_value() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("broken.rrd");
    let s = cdsim_suite::load("hole_z");
    let summary = RunJob::new(PlantKind::Physics)
        .controller(Broken(0))
        .recording(&rrd)
        .execute(&s)
        .unwrap();
    let e = summary.stop.error().unwrap();
    assert!(
        matches!(summary.stop, cdsim::run::Stop::Failed { .. }),
        "{:?}",
        summary.stop
    );
    for needle in [
        "t = 0.0050 s",
        "command.k_joint",
        "joint 10",
        "arm B joint 3",
        "NaN",
    ] {
        assert!(e.contains(needle), "`{needle}` not in {e}");
    }
    assert_eq!(summary.steps, 5);
    assert!(std::fs::metadata(&rrd).unwrap().len() > 0);
}

/// A controller that panics at its third tick.
struct Panics(u32);

impl Controller for Panics {
    fn name(&self) -> &str {
        "panics"
    }

    fn tick(&mut self, m: &Measurement) -> cdsim_controller::Result<JointCommand> {
        self.0 += 1;
        assert!(self.0 < 3, "the controller's own bug");
        Ok(JointCommand::hold(m.q, CellVector::repeat(100.0)))
    }
}

#[test]
fn a_panicking_controller_ends_the_run_and_keeps_the_recording() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("panics.rrd");
    let summary = RunJob::new(PlantKind::Physics)
        .controller(Panics(0))
        .recording(&rrd)
        .execute(&cdsim_suite::load("hole_z"))
        .unwrap();
    let e = summary.stop.error().unwrap();
    assert!(e.contains("panicked: the controller's own bug"), "{e}");
    assert_eq!(summary.steps, 2);
    assert!(std::fs::metadata(&rrd).unwrap().len() > 0);
}
