//! Every check of a scenario's values, in one place. [`ScenarioSpec::check`] is called once by
//! [`crate::scenario::loaded::Scenario::load`], so `inspect`, `run`, `probe-stiffness` and the baselines
//! reject the same files with the same message, naming table, field and value.

use cdsim_controller::controller::ControllerConfig;
use cdsim_controller::{ARM_DOF, CellVector, Error, Matrix6, Result, Vector6, validate};

use super::tables::{
    ArmSpec, ChannelSpec, HoleSpec, InterfaceSpec, PegSpec, PegTip, PhysicsSpec, PoseSpec,
    ScenarioSpec, Section, SensorsSpec, StiffnessSpec, TaskSpec, VelocitySource,
};

fn invalid(field: &str, message: String) -> Error {
    Error::Invalid {
        field: field.into(),
        message,
    }
}

/// A single finite value > 0.
fn positive(field: &str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(invalid(field, format!("= {v}: must be finite and > 0")))
    }
}

/// A per-step count of the physics (substeps, solver passes), in 1..=100.
fn step_count(field: &str, n: usize) -> Result<()> {
    if (1..=100).contains(&n) {
        Ok(())
    } else {
        Err(invalid(field, format!("{n} is not in 1..=100")))
    }
}

/// A single finite value ≥ 0.
fn non_negative(field: &str, v: f64) -> Result<()> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(invalid(field, format!("must be ≥ 0, got {v}")))
    }
}

impl ScenarioSpec {
    /// Checks every value of the scenario; the error names the table and field.
    pub fn check(&self) -> Result<()> {
        // The name names output files (`out/<name>.rrd`): a plain file name only.
        if self.name.is_empty() || self.name.starts_with('.') || self.name.contains(['/', '\\']) {
            return Err(invalid(
                "name",
                format!(
                    "`{}` must be a plain file name (no path separators, not starting with `.`)",
                    self.name
                ),
            ));
        }
        for (name, arm) in [("arm_a", &self.arm_a), ("arm_b", &self.arm_b)] {
            arm.check(name)?;
        }
        self.object
            .flange_to_object
            .check("object.flange_to_object")?;
        self.tool.flange_to_tool.check("tool.flange_to_tool")?;
        check_controller(&self.controller.cds, &self.joint_stiffness())?;
        self.stiffness.matrix()?;
        self.task.check(self.controller.cds.rate_hz)?;
        self.physics.check()?;
        let dt = 1.0 / self.controller.cds.rate_hz;
        self.interface.check(dt)?;
        let read_rate_hz = 1.0 / (dt * self.interface.period_ticks(dt) as f64);
        self.sensors.check(read_rate_hz)?;
        check_geometry(&self.peg, &self.hole)?;
        // A stroke that ends short of the completion depth can never succeed.
        let needed = super::tables::COMPLETE_DEPTH_SHARE * self.hole.depth;
        if self.task.depth < needed {
            return Err(invalid(
                "task.depth",
                format!(
                    "= {} m ends short of the {needed} m ({} % of hole.depth) an insertion must reach to complete",
                    self.task.depth,
                    100.0 * super::tables::COMPLETE_DEPTH_SHARE
                ),
            ));
        }
        Ok(())
    }

    /// The initial joint stiffness of both arms (diagonal of K_J), unchecked.
    pub fn joint_stiffness(&self) -> CellVector {
        let k = |arm: &ArmSpec, i: usize| arm.joint_stiffness.get(i).copied().unwrap_or(f64::NAN);
        CellVector::from_fn(|i, _| {
            if i < ARM_DOF {
                k(&self.arm_a, i)
            } else {
                k(&self.arm_b, i - ARM_DOF)
            }
        })
    }
}

impl InterfaceSpec {
    /// `dt`: the loop's tick (s).
    fn check(&self, dt: f64) -> Result<()> {
        if let Some(p) = self.control_period {
            positive("interface.control_period", p)?;
            let ticks = p / dt;
            if ticks.round() < 1.0 || (ticks - ticks.round()).abs() > 1e-6 * ticks {
                return Err(invalid(
                    "interface.control_period",
                    format!(
                        "= {p} s: must be a whole multiple of the loop's tick, 1/controller.rate_hz = {dt} s"
                    ),
                ));
            }
            if p > 1.0 {
                return Err(invalid(
                    "interface.control_period",
                    format!("= {p} s: must be ≤ 1 s"),
                ));
            }
        }
        for (field, v) in [("latency", self.latency), ("jitter", self.jitter)] {
            if v > 10_000 {
                return Err(invalid(
                    &format!("interface.{field}"),
                    format!("= {v} ticks: must be ≤ 10000"),
                ));
            }
        }
        if !(0.0..1.0).contains(&self.packet_loss) {
            return Err(invalid(
                "interface.packet_loss",
                format!("= {}: must be in [0, 1)", self.packet_loss),
            ));
        }
        positive("interface.velocity_cutoff_hz", self.velocity_cutoff_hz)?;
        let rate_hz = 1.0 / (dt * self.period_ticks(dt) as f64);
        if self.velocity == VelocitySource::Estimated && self.velocity_cutoff_hz >= 0.5 * rate_hz {
            return Err(invalid(
                "interface.velocity_cutoff_hz",
                format!(
                    "= {} Hz: must be below half the control rate ({} Hz)",
                    self.velocity_cutoff_hz,
                    0.5 * rate_hz
                ),
            ));
        }
        Ok(())
    }
}

impl SensorsSpec {
    /// `rate_hz`: the rate the controller reads the sensors at.
    fn check(&self, rate_hz: f64) -> Result<()> {
        for (name, c) in [
            ("joint_angle", &self.joint_angle),
            ("joint_velocity", &self.joint_velocity),
            ("force", &self.force),
            ("torque", &self.torque),
            ("external_torque", &self.external_torque),
        ] {
            c.check(&format!("sensors.{name}"), rate_hz)?;
        }
        Ok(())
    }
}

impl ChannelSpec {
    fn check(&self, table: &str, rate_hz: f64) -> Result<()> {
        for (field, v) in [
            ("noise", self.noise),
            ("bias", self.bias),
            ("drift", self.drift),
            ("quantum", self.quantum),
        ] {
            non_negative(&format!("{table}.{field}"), v)?;
        }
        if let Some(f) = self.cutoff_hz {
            positive(&format!("{table}.cutoff_hz"), f)?;
            // A cut-off at or above Nyquist is no filter the control rate can realise.
            if f >= 0.5 * rate_hz {
                return Err(invalid(
                    &format!("{table}.cutoff_hz"),
                    format!(
                        "= {f} Hz: must be below half the control rate ({} Hz)",
                        0.5 * rate_hz
                    ),
                ));
            }
        }
        Ok(())
    }
}

impl PoseSpec {
    fn check(&self, field: &str) -> Result<()> {
        validate::finite(&format!("{field}.xyz"), &self.xyz)?;
        validate::finite(&format!("{field}.rpy"), &self.rpy)
    }
}

impl ArmSpec {
    fn check(&self, name: &str) -> Result<()> {
        self.base.check(&format!("{name}.base"))?;
        let q = format!("{name}.q_init");
        if self.q_init.is_empty() {
            return Err(invalid(
                &q,
                "is not given: `cdsim place SCENARIO --write` solves both arms' start postures"
                    .to_owned(),
            ));
        }
        validate::length(&q, &self.q_init, ARM_DOF)?;
        validate::finite(&q, &self.q_init)?;
        let k = format!("{name}.joint_stiffness");
        validate::length(&k, &self.joint_stiffness, ARM_DOF)?;
        validate::positive(&k, &self.joint_stiffness)
    }
}

/// The controller's own checks, and its CMS profile for the scenario's start stiffness.
fn check_controller(c: &ControllerConfig, k_joint0: &CellVector) -> Result<()> {
    c.check()?;
    // The LWR's joint-impedance interface runs at 1 kHz (3 kHz at most): 20 kHz is generous.
    if c.rate_hz > 20_000.0 {
        return Err(invalid(
            "controller.rate_hz",
            format!("= {} Hz: must be ≤ 20000", c.rate_hz),
        ));
    }
    c.cms_profile(k_joint0).map(|_| ())
}

impl StiffnessSpec {
    /// K_cd from `[stiffness]`, checked symmetric positive definite.
    pub fn matrix(&self) -> Result<Matrix6> {
        let k = match (&self.matrix, self.translational, self.rotational) {
            (Some(rows), None, None) => {
                validate::length("stiffness.matrix", rows, 6)?;
                let mut k = Matrix6::zeros();
                for (i, row) in rows.iter().enumerate() {
                    validate::length(&format!("stiffness.matrix[{i}]"), row, 6)?;
                    for (j, v) in row.iter().enumerate() {
                        k[(i, j)] = *v;
                    }
                }
                k
            }
            (None, Some(t), Some(r)) => {
                validate::positive("stiffness.translational", &t)?;
                validate::positive("stiffness.rotational", &r)?;
                Matrix6::from_diagonal(&Vector6::new(t[0], t[1], t[2], r[0], r[1], r[2]))
            }
            _ => {
                return Err(invalid(
                    "stiffness",
                    "give either `matrix` or both `translational` and `rotational`".into(),
                ));
            }
        };
        validate::stiffness_matrix("stiffness", &k)?;
        Ok(k)
    }
}

impl TaskSpec {
    fn check(&self, rate_hz: f64) -> Result<()> {
        for (field, v) in [
            ("task.duration", self.duration),
            ("task.insertion_time", self.insertion_time),
            ("task.sample_rate_hz", self.sample_rate_hz),
        ] {
            validate::positive(field, &[v])?;
        }
        if self.duration * rate_hz > 1e8 {
            return Err(invalid(
                "task.duration",
                format!(
                    "{} s at {} Hz is over 10⁸ control ticks",
                    self.duration, rate_hz
                ),
            ));
        }
        non_negative("task.hold", self.hold)?;
        non_negative("task.depth", self.depth)?;
        validate::finite("task.misalignment_offset", &self.misalignment_offset)?;
        validate::finite("task.misalignment_tilt", &self.misalignment_tilt)?;
        validate::finite("task.misalignment_roll", &[self.misalignment_roll])?;
        validate::finite("task.hole_position_error", &self.hole_position_error)?;
        validate::finite("task.hole_orientation_error", &self.hole_orientation_error)
    }
}

impl PhysicsSpec {
    fn check(&self) -> Result<()> {
        validate::finite("physics.damping_ratio", &[self.damping_ratio])?;
        for (field, v) in [
            ("physics.prediction_distance", self.prediction_distance),
            (
                "physics.contact_frequency_hz",
                self.contact_frequency_hz.unwrap_or(1.0),
            ),
            ("physics.contact_damping_ratio", self.contact_damping_ratio),
            ("physics.max_joint_speed", self.max_joint_speed),
            ("physics.length_unit", self.length_unit),
        ] {
            positive(field, v)?;
        }
        if self.prediction_distance > 0.1 {
            return Err(invalid(
                "physics.prediction_distance",
                format!("= {} m: must be at most 0.1 m", self.prediction_distance),
            ));
        }
        if !(self.active_contact_distance >= 0.0 && self.active_contact_distance.is_finite()) {
            return Err(invalid(
                "physics.active_contact_distance",
                format!("{} must be finite and ≥ 0", self.active_contact_distance),
            ));
        }
        step_count("physics.substeps", self.substeps)?;
        step_count(
            "physics.stabilization_iterations",
            self.stabilization_iterations,
        )?;
        if !(self.friction >= 0.0 && self.friction.is_finite()) {
            return Err(invalid(
                "physics.friction",
                format!("{} must be finite and ≥ 0", self.friction),
            ));
        }
        Ok(())
    }
}

/// The peg and the hole: finite, positive where a size, and a peg that fits a hole that fits its
/// block.
fn check_geometry(peg: &PegSpec, hole: &HoleSpec) -> Result<()> {
    // The cell is a metre across: larger parts are typos, and parry's EPA fails on them.
    for (field, v) in [
        ("peg.diameter", peg.diameter),
        ("peg.width", peg.width),
        ("peg.height", peg.height),
        ("peg.length", peg.length),
        ("hole.clearance", hole.clearance),
        ("hole.depth", hole.depth),
        ("hole.block_width", hole.block_width),
        ("hole.bottom", hole.bottom),
        ("hole.chamfer", hole.chamfer),
    ] {
        if v.abs() > 1.0 {
            return Err(invalid(field, format!("= {v} m: must be at most 1 m")));
        }
    }
    check_peg(peg)?;
    if !(hole.clearance.is_finite() && hole.clearance > 0.0) {
        return Err(invalid(
            "hole.clearance",
            format!(
                "= {} m: the peg cannot fit (it must be > 0)",
                hole.clearance
            ),
        ));
    }
    positive("hole.depth", hole.depth)?;
    positive("hole.block_width", hole.block_width)?;
    positive("hole.bottom", hole.bottom)?;
    positive("hole.density", hole.density)?;
    // Each segment is up to three cuboids of the broad and narrow phase: 512 is a fine polygon
    // (0.002 % radius error) and a bounded world.
    if peg.shape == Section::Round && !(8..=512).contains(&hole.segments) {
        return Err(invalid(
            "hole.segments",
            format!("= {}: must be in 8..=512", hole.segments),
        ));
    }
    // A round hole's radius, a rectangular one's longer half side: where the wall is thinnest.
    let [a, b] = crate::scenario::scene::hole_half_section(peg, hole);
    let radius = a.max(b);
    if radius >= 0.5 * hole.block_width - 0.002 {
        return Err(invalid(
            "hole.block_width",
            format!(
                "= {} m leaves no wall around a {:.4} m hole",
                hole.block_width,
                2.0 * radius
            ),
        ));
    }
    let wall = 0.5 * hole.block_width - radius - 0.001;
    if !(hole.chamfer.is_finite()
        && hole.chamfer >= 0.0
        && hole.chamfer < hole.depth
        && hole.chamfer < wall)
    {
        return Err(invalid(
            "hole.chamfer",
            format!(
                "= {} m must be in [0, min(depth, {:.4} m)): below the hole's depth, with 1 mm of wall around it",
                hole.chamfer, wall
            ),
        ));
    }
    Ok(())
}

/// The peg alone: positive sizes of its section, a fillet that fits it, a tip its section can
/// have, and a length at least its width.
fn check_peg(peg: &PegSpec) -> Result<()> {
    positive("peg.length", peg.length)?;
    positive("peg.density", peg.density)?;
    positive("peg.edge_radius", peg.edge_radius)?;
    let (thinnest, thinnest_field) = match peg.shape {
        Section::Round => {
            positive("peg.diameter", peg.diameter)?;
            (peg.diameter, "diameter")
        }
        Section::Rectangular => {
            positive("peg.width", peg.width)?;
            positive("peg.height", peg.height)?;
            if peg.tip == PegTip::Round {
                return Err(invalid(
                    "peg.tip",
                    "= \"round\": a rectangular peg has a flat (filleted) end".into(),
                ));
            }
            if peg.width <= peg.height {
                (peg.width, "width")
            } else {
                (peg.height, "height")
            }
        }
    };
    if 2.0 * peg.edge_radius >= thinnest.min(peg.length) {
        return Err(invalid(
            "peg.edge_radius",
            format!(
                "= {} m: must be below half the peg's {thinnest_field} and length",
                peg.edge_radius
            ),
        ));
    }
    if peg.length < peg.across() {
        return Err(invalid(
            "peg.length",
            format!(
                "= {} m is shorter than the peg is across ({} m)",
                peg.length,
                peg.across()
            ),
        ));
    }
    Ok(())
}
