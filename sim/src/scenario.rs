//! Scenario files (TOML): the cell, its start state and (in later sections) the task.
//!
//! Every table rejects unknown fields, so a typo is an error naming the file and the field rather
//! than a silently ignored setting. Paths inside a scenario are relative to the scenario file.
//!
//! ```toml
//! name = "hole_z"
//!
//! [cell]
//! urdf = "../urdf/kuka_lwr4.urdf"
//!
//! [arm_a]                      # holds the object
//! base = { xyz = [0.0, 0.0, 0.0], rpy = [0.0, 0.0, 0.0] }
//! q_init = [0.0, -0.6, 0.0, 1.2, 0.0, -0.5, 0.0]            # rad
//! joint_stiffness = [600, 540, 450, 360, 240, 180, 120]      # N·m/rad
//!
//! [arm_b]                      # holds the tool
//! base = { xyz = [1.1, 0.0, 0.0], rpy = [0.0, 0.0, 3.141592653589793] }
//! q_init = [0.0, -0.6, 0.0, 1.2, 0.0, -0.5, 0.0]
//! joint_stiffness = [600, 540, 450, 360, 240, 180, 120]
//!
//! [object]                     # Σ_obj on arm A's flange: the hole mouth
//! flange_to_object = { xyz = [0.0, 0.0, 0.06], rpy = [0.0, 0.0, 0.0] }
//! hole_axis = "z"
//!
//! [tool]                       # Σ_T on arm B's flange: the peg tip
//! flange_to_tool = { xyz = [0.0, 0.0, 0.096], rpy = [0.0, 0.0, 0.0] }
//! ```

use std::path::{Path, PathBuf};

use cdsim_controller::cms::CmsProfile;
use cdsim_controller::controller::{ControllerConfig, Mode};
use cdsim_controller::validate;
use cdsim_controller::{
    ARM_DOF, ArmVector, CellVector, DualArmCell, Error, Matrix6, SerialChain, Vector6, dual_arm,
};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// Errors of loading and checking a scenario; each names the file and, where it can, the field.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error("{path}: cannot read scenario: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {message}")]
    Parse { path: PathBuf, message: String },
    #[error("{path}: {source}")]
    Field {
        path: PathBuf,
        source: cdsim_controller::Error,
    },
    #[error("{path}: {source}")]
    Cell {
        path: PathBuf,
        source: cdsim_controller::Error,
    },
}

/// A pose given as translation (m) and roll-pitch-yaw (rad, URDF convention R = Rz·Ry·Rx).
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PoseSpec {
    /// Translation, m.
    pub xyz: [f64; 3],
    /// Roll, pitch, yaw about the fixed x, y, z axes, rad.
    #[serde(default)]
    pub rpy: [f64; 3],
}

impl PoseSpec {
    /// The isometry this pose describes.
    pub fn isometry(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(self.xyz[0], self.xyz[1], self.xyz[2]),
            UnitQuaternion::from_euler_angles(self.rpy[0], self.rpy[1], self.rpy[2]),
        )
    }

    fn check(&self, field: &str) -> cdsim_controller::Result<()> {
        validate::finite(&format!("{field}.xyz"), &self.xyz)?;
        validate::finite(&format!("{field}.rpy"), &self.rpy)
    }
}

/// Which axis of Σ_obj the hole runs along. The hole opens towards +axis; the peg enters moving
/// along −axis.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum HoleAxis {
    X,
    Y,
    Z,
}

impl HoleAxis {
    /// Index 0, 1 or 2 of the axis.
    pub fn index(self) -> usize {
        match self {
            HoleAxis::X => 0,
            HoleAxis::Y => 1,
            HoleAxis::Z => 2,
        }
    }
}

/// `[cell]`: the robot description shared by both arms.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CellSpec {
    /// URDF of one arm, relative to the scenario file.
    pub urdf: PathBuf,
    /// Base link of the chain.
    #[serde(default = "default_base_link")]
    pub base_link: String,
    /// Flange (tip) link of the chain.
    #[serde(default = "default_flange_link")]
    pub flange_link: String,
}

fn default_base_link() -> String {
    "lwr_base_link".into()
}

fn default_flange_link() -> String {
    "lwr_flange".into()
}

/// `[arm_a]` / `[arm_b]`: one arm's placement and start state.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ArmSpec {
    /// Pose of the arm's base plate in the world (z up).
    pub base: PoseSpec,
    /// Initial joint angles, rad (7).
    pub q_init: Vec<f64>,
    /// Initial joint stiffness, N·m/rad (7), > 0.
    pub joint_stiffness: Vec<f64>,
}

/// `[object]`: the object frame Σ_obj on arm A's flange.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    /// `T_flange_obj`: Σ_obj (the hole mouth) in arm A's flange frame.
    pub flange_to_object: PoseSpec,
    /// The hole's axis in Σ_obj.
    pub hole_axis: HoleAxis,
}

/// `[tool]`: the tool frame Σ_T on arm B's flange.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ToolSpec {
    /// `T_flange_tool`: Σ_T (the peg tip, z along the peg) in arm B's flange frame.
    pub flange_to_tool: PoseSpec,
}

/// A whole scenario file.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSpec {
    /// Short name (used in summaries and recordings).
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    pub cell: CellSpec,
    pub arm_a: ArmSpec,
    pub arm_b: ArmSpec,
    pub object: ObjectSpec,
    pub tool: ToolSpec,
    #[serde(default)]
    pub controller: ControllerSpec,
    pub stiffness: StiffnessSpec,
    #[serde(default)]
    pub task: TaskSpec,
    #[serde(default)]
    pub physics: crate::physics::world::PhysicsSpec,
    #[serde(default)]
    pub peg: crate::physics::scene::PegSpec,
    #[serde(default)]
    pub hole: crate::physics::scene::HoleSpec,
}

/// `[controller]`: mode, rate, gains and the CMS profile. Every field has a tested default.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerSpec {
    /// `cds_cms` (the paper), `cms_only` or `fixed`.
    pub mode: Mode,
    /// Control rate, Hz.
    pub rate_hz: f64,
    /// K_ps of Eq. 10, 1/s.
    pub k_ps: f64,
    /// λ of the task inverses (m²).
    pub task_damping: f64,
    /// λ of the stiffness least squares (dimensionless).
    pub stiffness_damping: f64,
    /// CLIK gain of the object position task, 1/s.
    pub object_gain: f64,
    /// CLIK gain of the relative pose task, 1/s.
    pub relative_gain: f64,
    /// Joint speed cap, rad/s.
    pub max_joint_speed: f64,
    /// Limit-avoidance margin, rad.
    pub limit_margin: f64,
    /// Limit-avoidance push at the limit, rad/s.
    pub limit_gain: f64,
    /// Arm A's K_scales (7); default: arm_a.joint_stiffness divided by its first element.
    pub k_scales_a: Option<Vec<f64>>,
    /// Arm B's K_scales (7); default: arm_b.joint_stiffness divided by its first element.
    pub k_scales_b: Option<Vec<f64>>,
    /// [min, max] of each k_cms, N·m/rad.
    pub k_cms_bounds: [f64; 2],
}

impl Default for ControllerSpec {
    fn default() -> Self {
        let c = ControllerConfig::default();
        Self {
            mode: c.mode,
            rate_hz: 1.0 / c.dt,
            k_ps: c.k_ps,
            task_damping: c.task_damping,
            stiffness_damping: c.stiffness_damping,
            object_gain: c.object_gain,
            relative_gain: c.relative_gain,
            max_joint_speed: c.max_joint_speed,
            limit_margin: c.limit_margin,
            limit_gain: c.limit_gain,
            k_scales_a: None,
            k_scales_b: None,
            k_cms_bounds: [c.cms.k_min, c.cms.k_max],
        }
    }
}

/// `[stiffness]`: the desired Cartesian stiffness K_cd of the tool relative to the object, in
/// Σ_obj. Either `matrix` (full 6×6, symmetric positive definite) or the two diagonals.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct StiffnessSpec {
    /// Diagonal of the translational block, N/m.
    pub translational: Option<[f64; 3]>,
    /// Diagonal of the rotational block, N·m/rad.
    pub rotational: Option<[f64; 3]>,
    /// The full 6×6 matrix, rows, blocks [[N/m, N/rad], [N/rad, N·m/rad]].
    pub matrix: Option<Vec<Vec<f64>>>,
}

/// `[task]`: timing and the relative trajectory of the tool in Σ_obj.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct TaskSpec {
    /// Length of the run, s.
    pub duration: f64,
    /// Time at the approach pose before the insertion starts, s (the stiffness settles).
    pub hold: f64,
    /// Duration of the motion from the approach pose to full depth, s.
    pub insertion_time: f64,
    /// Depth of the tip below the mouth at the end of the insertion, m (the motion runs along
    /// −axis from the start pose, so its length is the start's distance to the mouth plus this).
    pub depth: f64,
    /// Sampling rate of the summary's time series, Hz.
    pub sample_rate_hz: f64,
    /// Start offset of the peg tip from the hole axis, m, along the two axes of Σ_obj after the
    /// hole axis in cyclic order (hole along z: [x, y]).
    pub misalignment_offset: [f64; 2],
    /// Start tilt of the peg about those two axes, rad.
    pub misalignment_tilt: [f64; 2],
}

impl Default for TaskSpec {
    fn default() -> Self {
        Self {
            duration: 8.0,
            hold: 4.0,
            insertion_time: 3.0,
            depth: 0.04,
            sample_rate_hz: 50.0,
            misalignment_offset: [0.0, 0.0],
            misalignment_tilt: [0.0, 0.0],
        }
    }
}

/// Names a field by its table: `k_scales_a` → `controller.k_scales_a`.
fn prefix_field(mut e: Error, prefix: &str) -> Error {
    if let Error::Invalid { field, .. }
    | Error::WrongLength { field, .. }
    | Error::NonPositive { field, .. }
    | Error::NonFinite { field, .. } = &mut e
    {
        field.insert_str(0, prefix);
    }
    e
}

/// A loaded and checked scenario.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// The file it came from.
    pub path: PathBuf,
    /// Its contents.
    pub spec: ScenarioSpec,
}

impl Scenario {
    /// Reads, parses and checks a scenario file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ScenarioError> {
        let path = path.as_ref().to_owned();
        let text = std::fs::read_to_string(&path).map_err(|source| ScenarioError::Read {
            path: path.clone(),
            source,
        })?;
        Self::from_toml(&text, path)
    }

    /// Parses and checks scenario text; `path` names it in errors and anchors relative paths.
    pub fn from_toml(text: &str, path: impl Into<PathBuf>) -> Result<Self, ScenarioError> {
        let path = path.into();
        let spec: ScenarioSpec = toml::from_str(text).map_err(|e| ScenarioError::Parse {
            path: path.clone(),
            message: e.to_string().trim_end().to_owned(),
        })?;
        let scenario = Self { path, spec };
        scenario.check().map_err(|source| ScenarioError::Field {
            path: scenario.path.clone(),
            source,
        })?;
        Ok(scenario)
    }

    fn check(&self) -> cdsim_controller::Result<()> {
        let s = &self.spec;
        for (name, arm) in [("arm_a", &s.arm_a), ("arm_b", &s.arm_b)] {
            arm.base.check(&format!("{name}.base"))?;
            let q = format!("{name}.q_init");
            validate::length(&q, &arm.q_init, ARM_DOF)?;
            validate::finite(&q, &arm.q_init)?;
            let k = format!("{name}.joint_stiffness");
            validate::length(&k, &arm.joint_stiffness, ARM_DOF)?;
            validate::positive(&k, &arm.joint_stiffness)?;
        }
        s.object.flange_to_object.check("object.flange_to_object")?;
        s.tool.flange_to_tool.check("tool.flange_to_tool")?;
        self.controller_config()?;
        self.k_desired()?;
        s.physics.check()?;
        validate::finite("peg", &[s.peg.diameter, s.peg.length, s.peg.density])?;
        validate::finite(
            "hole",
            &[
                s.hole.clearance,
                s.hole.depth,
                s.hole.block_width,
                s.hole.bottom,
                s.hole.chamfer,
                s.hole.density,
            ],
        )?;
        let t = &s.task;
        for (field, v) in [
            ("task.duration", t.duration),
            ("task.insertion_time", t.insertion_time),
            ("task.sample_rate_hz", t.sample_rate_hz),
        ] {
            validate::positive(field, &[v])?;
        }
        if t.duration * s.controller.rate_hz > 1e8 {
            return Err(Error::Invalid {
                field: "task.duration".into(),
                message: format!(
                    "{} s at {} Hz is over 10⁸ control ticks",
                    t.duration, s.controller.rate_hz
                ),
            });
        }
        for (field, v) in [("task.hold", t.hold), ("task.depth", t.depth)] {
            validate::finite(field, &[v])?;
            if v < 0.0 {
                return Err(Error::Invalid {
                    field: field.into(),
                    message: format!("must be ≥ 0, got {v}"),
                });
            }
        }
        Ok(())
    }

    /// The controller settings, checked.
    pub fn controller_config(&self) -> cdsim_controller::Result<ControllerConfig> {
        let c = &self.spec.controller;
        validate::positive("controller.rate_hz", &[c.rate_hz])?;
        let scales = |given: &Option<Vec<f64>>, arm: &ArmSpec| -> Vec<f64> {
            given.clone().unwrap_or_else(|| {
                let k0 = arm.joint_stiffness[0];
                arm.joint_stiffness.iter().map(|k| k / k0).collect()
            })
        };
        let cms = CmsProfile::new(
            &scales(&c.k_scales_a, &self.spec.arm_a),
            &scales(&c.k_scales_b, &self.spec.arm_b),
            c.k_cms_bounds[0],
            c.k_cms_bounds[1],
        )
        .map_err(|e| prefix_field(e, "controller."))?;
        let config = ControllerConfig {
            mode: c.mode,
            dt: 1.0 / c.rate_hz,
            k_ps: c.k_ps,
            task_damping: c.task_damping,
            stiffness_damping: c.stiffness_damping,
            object_gain: c.object_gain,
            relative_gain: c.relative_gain,
            max_joint_speed: c.max_joint_speed,
            limit_margin: c.limit_margin,
            limit_gain: c.limit_gain,
            cms,
        };
        config.check()?;
        Ok(config)
    }

    /// K_cd from `[stiffness]`, checked symmetric positive definite.
    pub fn k_desired(&self) -> cdsim_controller::Result<Matrix6> {
        let st = &self.spec.stiffness;
        let k = match (&st.matrix, st.translational, st.rotational) {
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
                return Err(Error::Invalid {
                    field: "stiffness".into(),
                    message: "give either `matrix` or both `translational` and `rotational`".into(),
                });
            }
        };
        validate::stiffness_matrix("stiffness", &k)?;
        Ok(k)
    }

    /// The URDF path, resolved against the scenario file's folder.
    pub fn urdf_path(&self) -> PathBuf {
        self.resolve(&self.spec.cell.urdf)
    }

    /// Resolves a path given in the scenario relative to the scenario file.
    pub fn resolve(&self, p: &Path) -> PathBuf {
        if p.is_absolute() {
            p.to_owned()
        } else {
            self.path.parent().unwrap_or(Path::new(".")).join(p)
        }
    }

    /// Builds the kinematic cell (reads the URDF).
    pub fn cell(&self) -> Result<DualArmCell, ScenarioError> {
        let s = &self.spec;
        let chain =
            SerialChain::from_urdf_file(self.urdf_path(), &s.cell.base_link, &s.cell.flange_link)
                .map_err(|source| ScenarioError::Cell {
                path: self.path.clone(),
                source,
            })?;
        Ok(DualArmCell {
            arm_a: chain.clone(),
            arm_b: chain,
            t_world_base_a: s.arm_a.base.isometry(),
            t_world_base_b: s.arm_b.base.isometry(),
            t_flange_obj: s.object.flange_to_object.isometry(),
            t_flange_tool: s.tool.flange_to_tool.isometry(),
        })
    }

    /// The initial configuration `[q_A; q_B]`.
    pub fn q_init(&self) -> CellVector {
        dual_arm::join(
            &ArmVector::from_column_slice(&self.spec.arm_a.q_init),
            &ArmVector::from_column_slice(&self.spec.arm_b.q_init),
        )
    }

    /// The start configuration: `q_init` with arm B moved (by IK) so that the peg starts at the
    /// approach pose displaced by `task.misalignment_offset` and tilted by `misalignment_tilt`.
    pub fn start_configuration(&self, cell: &DualArmCell) -> Result<CellVector, ScenarioError> {
        let q = self.q_init();
        let t = &self.spec.task;
        if t.misalignment_offset == [0.0; 2] && t.misalignment_tilt == [0.0; 2] {
            return Ok(q);
        }
        let a = self.spec.object.hole_axis.index();
        let (u, v) = (
            Vector3::ith((a + 1) % 3, 1.0),
            Vector3::ith((a + 2) % 3, 1.0),
        );
        let state = cell.state(&q);
        let aligned = state.t_obj_tool;
        let tilt = UnitQuaternion::from_scaled_axis(
            u * t.misalignment_tilt[0] + v * t.misalignment_tilt[1],
        );
        let offset = u * t.misalignment_offset[0] + v * t.misalignment_offset[1];
        // Tilt about the tip, then shift: both expressed in Σ_obj.
        let target_obj_tool = Isometry3::from_parts(
            Translation3::from(aligned.translation.vector + offset),
            tilt * aligned.rotation,
        );
        let t_world_tool = state.t_world_obj * target_obj_tool;
        let t_base_flange =
            cell.t_world_base_b.inverse() * t_world_tool * cell.t_flange_tool.inverse();
        let (_, qb0) = dual_arm::split(&q);
        let qb = cdsim_controller::ik::solve(
            &cell.arm_b,
            &t_base_flange,
            &qb0,
            &qb0,
            &Default::default(),
            "arm B at the misaligned approach pose (task.misalignment_*)",
        )
        .map_err(|source| ScenarioError::Field {
            path: self.path.clone(),
            source,
        })?;
        Ok(dual_arm::join(&dual_arm::split(&q).0, &qb))
    }

    /// The initial joint stiffness of both arms (diagonal of K_J).
    pub fn joint_stiffness(&self) -> CellVector {
        dual_arm::join(
            &ArmVector::from_column_slice(&self.spec.arm_a.joint_stiffness),
            &ArmVector::from_column_slice(&self.spec.arm_b.joint_stiffness),
        )
    }
}
