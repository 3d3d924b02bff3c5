//! `cdsim inspect`: the kinematic and stiffness state of the cell at one configuration.

use std::fmt;

use cdsim_controller::stiffness::{self, ellipse};
use cdsim_controller::{
    ARM_DOF, ArmVector, CELL_DOF, CellVector, DualArmState, Matrix6, dual_arm, validate,
};
use serde::Serialize;

use crate::error::{Error, Result};
use crate::interface::plant::PlantKind;
use crate::json_matrix::{homogeneous, rows};
use crate::run::cost::RunCost;
use crate::scenario::loaded::Scenario;

/// What `cdsim inspect` is asked to show instead of the scenario's start (rad; N·m/rad).
#[derive(Clone, Debug, Default)]
pub struct Overrides {
    /// Arm A's joint angles (7).
    pub q_a: Option<Vec<f64>>,
    /// Arm B's joint angles (7).
    pub q_b: Option<Vec<f64>>,
    /// Joint stiffness of both arms (14, arm A then arm B).
    pub k_joint: Option<Vec<f64>>,
}

fn arm_override(field: &str, values: &Option<Vec<f64>>, default: ArmVector) -> Result<ArmVector> {
    let Some(v) = values else {
        return Ok(default);
    };
    let check = validate::length(field, v, ARM_DOF).and_then(|()| validate::finite(field, v));
    check.map_err(|cause| Error::Controller {
        what: "command line".into(),
        cause,
    })?;
    Ok(ArmVector::from_column_slice(v))
}

/// One arm's part of the report.
#[derive(Debug, Serialize)]
pub struct ArmReport {
    /// Joint angles (rad).
    pub q: Vec<f64>,
    /// Flange pose in the arm's base frame.
    #[serde(rename = "T_base_flange")]
    pub t_base_flange: Vec<Vec<f64>>,
    /// Geometric Jacobian of the flange origin in the base frame, rows [vx vy vz wx wy wz].
    #[serde(rename = "J_base_flange")]
    pub j_base_flange: Vec<Vec<f64>>,
}

/// One projected ellipse of the report.
#[derive(Debug, Serialize)]
pub struct EllipseReport {
    pub alpha_max: f64,
    pub alpha_min: f64,
    pub phi: f64,
}

/// Everything `cdsim inspect` prints. Matrices are arrays of rows, SI units.
#[derive(Debug, Serialize)]
pub struct InspectReport {
    pub scenario: String,
    #[serde(rename = "T_world_base_a")]
    pub t_world_base_a: Vec<Vec<f64>>,
    #[serde(rename = "T_world_base_b")]
    pub t_world_base_b: Vec<Vec<f64>>,
    #[serde(rename = "T_flange_obj")]
    pub t_flange_obj: Vec<Vec<f64>>,
    #[serde(rename = "T_flange_tool")]
    pub t_flange_tool: Vec<Vec<f64>>,
    pub arm_a: ArmReport,
    pub arm_b: ArmReport,
    #[serde(rename = "T_world_obj")]
    pub t_world_obj: Vec<Vec<f64>>,
    #[serde(rename = "T_world_tool")]
    pub t_world_tool: Vec<Vec<f64>>,
    #[serde(rename = "T_obj_tool")]
    pub t_obj_tool: Vec<Vec<f64>>,
    #[serde(rename = "J_rel")]
    pub j_rel: Vec<Vec<f64>>,
    /// σ_max/σ_min of J_rel.
    #[serde(rename = "J_rel_condition_number")]
    pub j_rel_condition_number: f64,
    #[serde(rename = "K_joint")]
    pub k_joint: Vec<f64>,
    #[serde(rename = "K_c")]
    pub k_c: Vec<Vec<f64>>,
    /// The desired stiffness K_des (Σ_obj), the scenario's `[stiffness]`.
    #[serde(rename = "K_des")]
    pub k_des: Vec<Vec<f64>>,
    /// e_K = ‖K_c − K_des‖_F / ‖K_des‖_F at this configuration and stiffness.
    #[serde(rename = "e_K")]
    pub e_k: f64,
    /// The paper's reported final e_K for this experiment, where it reports one.
    #[serde(rename = "e_K_paper")]
    pub e_k_paper: Option<f64>,
    /// Where the report is taken: "start" (the run's first configuration, after
    /// `task.misalignment_*`) or "given" (`--q-a`/`--q-b`).
    pub at: &'static str,
    /// Projected translational ellipses of K_c, keyed "xy", "xz", "yz".
    pub ellipses: std::collections::BTreeMap<&'static str, EllipseReport>,
    /// What `cdsim run` of this scenario in the physics will cost ([`crate::cost`]).
    pub physics_run_cost: RunCost,
    /// How far Σ_obj at this posture is from `object.world_pose`, where `cdsim place` puts it
    /// (m, rad).
    pub world_pose_offset: [f64; 2],
    /// Each arm's robot model: chain, colliders, fixed links, the model checks' findings.
    pub robots: Vec<super::robot_report::RobotReport>,
    /// The contact shapes the physics builds, in the flange frames that carry them: what a twin
    /// of the cell in another simulator needs (`benches/mujoco_twin.py`).
    pub geometry: Geometry,
}

/// The peg and the block as the physics builds them (`physics::shapes`), SI units.
#[derive(Debug, Serialize)]
pub struct Geometry {
    /// The peg on arm B's flange: a cylinder along the z axis of `T_flange_peg` (its centre).
    pub peg: PegGeometry,
    /// The block's cuboids on arm A's flange.
    pub block: Vec<BoxGeometry>,
    /// The F/T sensor's measuring face on arm B's flange (the peg's base, axes of Σ_T): where
    /// the physics reads the wrench on the peg.
    #[serde(rename = "T_flange_sensor")]
    pub t_flange_sensor: Vec<Vec<f64>>,
    /// Densities, kg/m³.
    pub peg_density: f64,
    pub block_density: f64,
    /// Friction coefficient of peg and block.
    pub friction: f64,
}

#[derive(Debug, Serialize)]
pub struct PegGeometry {
    pub radius: f64,
    /// Half its length along its axis (a round tip's hemispheres included).
    pub half_length: f64,
    /// The flat end's edge fillet (0 for a round tip, a capsule).
    pub edge_radius: f64,
    /// "flat" (a cylinder) or "round" (a capsule).
    pub tip: &'static str,
    /// A rectangular peg's half sizes along x and y of its frame (its radius is then the
    /// first); absent for a round peg.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub half_section: Option<[f64; 2]>,
    #[serde(rename = "T_flange_peg")]
    pub t_flange_peg: Vec<Vec<f64>>,
}

#[derive(Debug, Serialize)]
pub struct BoxGeometry {
    pub half_extents: [f64; 3],
    #[serde(rename = "T_flange_box")]
    pub t_flange_box: Vec<Vec<f64>>,
}

impl Geometry {
    fn of(scenario: &Scenario, cell: &cdsim_controller::DualArmCell) -> Self {
        use crate::scenario::scene::{self, PegProfile};
        let s = scenario.spec();
        let shape = scene::peg_shape(&s.peg);
        let (radius, half_length, edge_radius, tip) = match shape.profile {
            PegProfile::Capsule {
                radius,
                half_height,
            } => (radius, half_height + radius, 0.0, "round"),
            PegProfile::RoundCylinder {
                radius,
                half_height,
                edge_radius,
            } => (radius, half_height, edge_radius, "flat"),
            PegProfile::RoundCuboid {
                half_extents,
                edge_radius,
            } => (half_extents.x, half_extents.z, edge_radius, "flat"),
        };
        let peg = PegGeometry {
            radius,
            half_length,
            edge_radius,
            tip,
            half_section: matches!(shape.profile, PegProfile::RoundCuboid { .. })
                .then(|| s.peg.half_section()),
            t_flange_peg: homogeneous(&(cell.t_flange_tool * shape.t_tool_centre)),
        };
        let t_flange_obj = cell.t_flange_obj * scenario.hole().t_obj_hole;
        let block = scene::hole_pieces(&s.peg, &s.hole, s.object.hole_axis.index())
            .into_iter()
            .map(|p| BoxGeometry {
                half_extents: p.half_extents.into(),
                t_flange_box: homogeneous(&(t_flange_obj * p.pose)),
            })
            .collect();
        let t_flange_sensor =
            cell.t_flange_tool * nalgebra::Translation3::new(0.0, 0.0, -s.peg.length);
        Self {
            peg,
            block,
            t_flange_sensor: homogeneous(&t_flange_sensor),
            peg_density: s.peg.density,
            block_density: s.hole.density,
            friction: s.physics.friction,
        }
    }
}

/// Condition number σ_max/σ_min of a 6×14 Jacobian (∞ when rank-deficient).
pub fn condition_number(state: &DualArmState) -> f64 {
    let sv = state.j_rel.svd(false, false).singular_values;
    let (min, max) = (sv.min(), sv.max());
    if min > 0.0 { max / min } else { f64::INFINITY }
}

impl InspectReport {
    /// The report where a run starts (the scenario's start configuration, after the task's
    /// misalignment) with its joint stiffness, or at `overrides`.
    pub fn of(scenario: &Scenario, overrides: &Overrides) -> Result<Self> {
        let start = scenario.start_configuration(&scenario.cell())?;
        let (qa0, qb0) = dual_arm::split(&start);
        let q = dual_arm::join(
            &arm_override("--q-a", &overrides.q_a, qa0)?,
            &arm_override("--q-b", &overrides.q_b, qb0)?,
        );
        let k = match &overrides.k_joint {
            None => scenario.joint_stiffness(),
            Some(v) => {
                validate::length("--k-joint", v, CELL_DOF)
                    .and_then(|()| validate::positive("--k-joint", v))
                    .map_err(|cause| Error::Controller {
                        what: "command line".into(),
                        cause,
                    })?;
                CellVector::from_column_slice(v)
            }
        };
        let mut r = Self::new(scenario, &q, &k)?;
        if overrides.q_a.is_some() || overrides.q_b.is_some() {
            r.at = "given";
        }
        Ok(r)
    }

    /// The report at configuration `q` with joint stiffness `k_joint`.
    pub fn new(scenario: &Scenario, q: &CellVector, k_joint: &CellVector) -> Result<Self> {
        let cell = scenario.cell();
        let state = cell.state(q);
        let k_c = stiffness::cartesian_stiffness(&state.j_rel, k_joint, None).map_err(|cause| {
            Error::Controller {
                what: format!(
                    "{}: cannot map the joint stiffness",
                    scenario.path.display()
                ),
                cause,
            }
        })?;
        let k_des = scenario.k_desired();
        let (qa, qb) = dual_arm::split(q);
        let arm = |q: &cdsim_controller::ArmVector, s: &cdsim_controller::ChainState| ArmReport {
            q: q.iter().copied().collect(),
            t_base_flange: homogeneous(&s.t_base_tip),
            j_base_flange: rows(&cdsim_controller::kinematics::point_jacobian(
                s,
                &s.t_base_tip.translation.vector,
            )),
        };
        Ok(Self {
            scenario: scenario.spec().name.clone(),
            t_world_base_a: homogeneous(&cell.t_world_base_a),
            t_world_base_b: homogeneous(&cell.t_world_base_b),
            t_flange_obj: homogeneous(&cell.t_flange_obj),
            t_flange_tool: homogeneous(&cell.t_flange_tool),
            arm_a: arm(&qa, &state.arm_a),
            arm_b: arm(&qb, &state.arm_b),
            world_pose_offset: {
                let d = scenario.spec().object.world_pose().inverse() * state.t_world_obj;
                [d.translation.vector.norm(), d.rotation.angle()]
            },
            t_world_obj: homogeneous(&state.t_world_obj),
            t_world_tool: homogeneous(&state.t_world_tool),
            t_obj_tool: homogeneous(&state.t_obj_tool),
            j_rel: rows(&state.j_rel),
            j_rel_condition_number: condition_number(&state),
            k_joint: k_joint.iter().copied().collect(),
            k_c: rows(&k_c),
            k_des: rows(&k_des),
            e_k: stiffness::stiffness_error(&k_c, &k_des),
            e_k_paper: crate::scenario::paper::paper_e_k(&scenario.spec().name),
            at: "start",
            ellipses: ellipses(&k_c),
            physics_run_cost: RunCost::of(scenario, PlantKind::Physics),
            robots: super::robot_report::RobotReport::of(scenario),
            geometry: Geometry::of(scenario, &cell),
        })
    }
}

fn ellipses(k_c: &Matrix6) -> std::collections::BTreeMap<&'static str, EllipseReport> {
    ellipse::plane_ellipses(k_c)
        .into_iter()
        .map(|e| {
            (
                e.plane.name(),
                EllipseReport {
                    alpha_max: e.alpha_max,
                    alpha_min: e.alpha_min,
                    phi: e.phi,
                },
            )
        })
        .collect()
}

struct Rows<'a>(&'a [Vec<f64>], usize);

impl fmt::Display for Rows<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for row in self.0 {
            write!(f, "{:indent$}", "", indent = self.1)?;
            for v in row {
                write!(f, " {v:>10.5}")?;
            }
            writeln!(f)?;
        }
        Ok(())
    }
}

fn fmt_vec(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x:.4}"))
        .collect::<Vec<_>>()
        .join(", ")
}

impl fmt::Display for InspectReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "scenario {} (at {})",
            self.scenario,
            if self.at == "start" {
                "the run's start, after the task's misalignment"
            } else {
                "the given joint angles"
            }
        )?;
        for (name, arm) in [
            ("arm A (object)", &self.arm_a),
            ("arm B (tool)", &self.arm_b),
        ] {
            writeln!(f, "\n{name}: q = [{}] rad", fmt_vec(&arm.q))?;
            writeln!(f, "  T_base_flange:")?;
            write!(f, "{}", Rows(&arm.t_base_flange, 2))?;
        }
        writeln!(f, "\nT_world_obj:")?;
        write!(f, "{}", Rows(&self.t_world_obj, 0))?;
        writeln!(
            f,
            "  {:.3} mm / {:.3} mrad from object.world_pose (where `cdsim place` puts it)",
            1e3 * self.world_pose_offset[0],
            1e3 * self.world_pose_offset[1]
        )?;
        writeln!(f, "T_obj_tool (tool in the object frame):")?;
        write!(f, "{}", Rows(&self.t_obj_tool, 0))?;
        writeln!(
            f,
            "J_rel (6×14, rows [v; ω] in Σ_obj, cols [q_A; q_B]): condition number {:.2}",
            self.j_rel_condition_number
        )?;
        writeln!(
            f,
            "K_joint (N·m/rad): A [{}]  B [{}]",
            fmt_vec(&self.k_joint[..ARM_DOF]),
            fmt_vec(&self.k_joint[ARM_DOF..])
        )?;
        writeln!(f, "K_c (Eq. 3, Σ_obj; N/m, N/rad, N·m/rad):")?;
        write!(f, "{}", Rows(&self.k_c, 0))?;
        writeln!(f, "K_des (Σ_obj):")?;
        write!(f, "{}", Rows(&self.k_des, 0))?;
        writeln!(
            f,
            "e_K = ‖K_c − K_des‖_F / ‖K_des‖_F = {:.2} %{}",
            100.0 * self.e_k,
            match self.e_k_paper {
                Some(p) => format!(
                    " (the paper's final e_K for this experiment: {:.0} %)",
                    100.0 * p
                ),
                None => String::new(),
            }
        )?;
        writeln!(f, "projected translational ellipses:")?;
        for (plane, e) in &self.ellipses {
            writeln!(
                f,
                "  {plane}: alpha_max {:9.2} N/m  alpha_min {:9.2} N/m  phi {:7.2}°",
                e.alpha_max,
                e.alpha_min,
                e.phi.to_degrees()
            )?;
        }
        let c = &self.physics_run_cost;
        writeln!(
            f,
            "physics run: {} ticks, {} physics steps, {} block colliders: about {:.0} s of compute",
            c.ticks, c.physics_steps, c.block_pieces, c.estimate_s
        )?;
        writeln!(f, "robots:")?;
        for r in &self.robots {
            write!(f, "{r}")?;
        }
        Ok(())
    }
}
