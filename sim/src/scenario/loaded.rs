//! A loaded scenario: the file's tables ([`crate::spec`]), checked, and its URDF read once.
//!
//! Paths inside a scenario are relative to the scenario file.

use std::path::{Path, PathBuf};

use cdsim_controller::{ArmVector, CellVector, DualArmCell, Matrix6, SerialChain, dual_arm};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::error::{Error, Result};
use serde::Deserialize;

use crate::scenario::scene::Hole;
use crate::scenario::tables::ScenarioSpec;
use crate::scenario::trajectory::InsertionTrajectory;

/// A loaded and checked scenario.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// The file it came from.
    pub path: PathBuf,
    /// Its contents, checked: read them with [`Scenario::spec`], vary them with
    /// [`Scenario::with`].
    spec: ScenarioSpec,
    /// The file's table as parsed, which [`Scenario::with`] edits.
    table: toml::Table,
    /// The URDF of one arm (both arms use it), as parsed once at load.
    pub robot: urdf_rs::Robot,
    /// The controller's chain `cell.base_link` → `cell.flange_link` of that URDF.
    pub chain: SerialChain,
    /// K_des from `[stiffness]`, checked symmetric positive definite at load.
    k_des: Matrix6,
}

impl Scenario {
    /// Reads, parses and checks a scenario file, and reads its URDF.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref().to_owned();
        let text = std::fs::read_to_string(&path).map_err(|cause| Error::Io {
            path: path.clone(),
            what: "cannot read scenario",
            cause,
        })?;
        Self::from_toml(&text, path)
    }

    /// Parses and checks scenario text; `path` names it in errors and anchors relative paths.
    pub fn from_toml(text: &str, path: impl Into<PathBuf>) -> Result<Self> {
        let path = path.into();
        let parse = |e: toml::de::Error| Error::Parse {
            path: path.clone(),
            message: e.to_string().trim_end().to_owned(),
        };
        // Parsed from the text (errors with line numbers), and kept as a table for `with`.
        let spec: ScenarioSpec = toml::from_str(text).map_err(parse)?;
        let table: toml::Table = toml::from_str(text).map_err(parse)?;
        Self::checked(spec, table, path)
    }

    /// The same scenario with `edits` applied — each a dotted path of the scenario file
    /// (`physics.friction`, `task.hole_position_error[0]`) and its value — loaded and checked as
    /// a file would be: the one way to vary a scenario (sweep cases, baseline variants, converge
    /// rows, probes). An error names the scenario file and the path or field.
    pub fn with<P: AsRef<str>>(&self, edits: &[(P, toml::Value)]) -> Result<Scenario> {
        let mut table = self.table.clone();
        for (p, v) in edits {
            let p = p.as_ref();
            set_path(&mut table, p, v.clone()).map_err(|message| Error::Parse {
                path: self.path.clone(),
                message: format!("{p}: {message}"),
            })?;
        }
        let spec = ScenarioSpec::deserialize(toml::Value::Table(table.clone())).map_err(|e| {
            Error::Parse {
                path: self.path.clone(),
                message: format!(
                    "with {}: {}",
                    edits
                        .iter()
                        .map(|(p, v)| format!("{} = {v}", p.as_ref()))
                        .collect::<Vec<_>>()
                        .join(", "),
                    e.to_string().trim_end()
                ),
            }
        })?;
        Self::checked(spec, table, self.path.clone())
    }

    /// The same scenario with a typed edit of its tables, loaded and checked as a file would
    /// be: how the code itself varies a scenario (the baselines' entries and perturbed starts,
    /// the comparison's profiles, the probes, converge's settings). A user's dotted paths go
    /// through [`Scenario::with`].
    pub fn edited(&self, edit: impl FnOnce(&mut ScenarioSpec)) -> Result<Scenario> {
        let mut spec = self.spec.clone();
        edit(&mut spec);
        let table = toml::Table::try_from(&spec)
            .map_err(|e| Error::serialise(&self.path, "the edited scenario", e))?;
        Self::checked(spec, table, self.path.clone())
    }

    /// The scenario's tables, checked.
    pub fn spec(&self) -> &ScenarioSpec {
        &self.spec
    }

    /// The scenario's table as parsed (with the edits of [`Scenario::with`]).
    pub fn table(&self) -> &toml::Table {
        &self.table
    }

    fn checked(spec: ScenarioSpec, table: toml::Table, path: PathBuf) -> Result<Self> {
        spec.check().map_err(|cause| Error::Field {
            path: path.clone(),
            cause,
        })?;
        let urdf = resolve(&path, &spec.cell.urdf);
        let urdf_error = |cause| Error::Urdf {
            path: path.clone(),
            cause,
        };
        let robot = std::fs::read_to_string(&urdf)
            .map_err(|e| e.to_string())
            .and_then(|t| urdf_rs::read_from_string(&t).map_err(|e| e.to_string()))
            .map_err(|message| {
                urdf_error(cdsim_controller::Error::Urdf {
                    path: urdf.clone(),
                    message,
                })
            })?;
        check_urdf_bodies(&robot).map_err(|message| {
            urdf_error(cdsim_controller::Error::Urdf {
                path: urdf.clone(),
                message,
            })
        })?;
        let chain =
            SerialChain::from_robot(&robot, &urdf, &spec.cell.base_link, &spec.cell.flange_link)
                .map_err(urdf_error)?;
        // The start posture against the URDF's joint limits (the one check that needs the URDF).
        let (lower, upper) = chain.position_limits();
        for (name, arm) in [("arm_a", &spec.arm_a), ("arm_b", &spec.arm_b)] {
            for (i, q) in arm.q_init.iter().enumerate() {
                if *q < lower[i] || *q > upper[i] {
                    return Err(Error::Field {
                        path: path.clone(),
                        cause: cdsim_controller::Error::Invalid {
                            field: format!("{name}.q_init"),
                            message: format!(
                                "joint {} at {q} rad is outside its URDF limits [{}, {}]",
                                i + 1,
                                lower[i],
                                upper[i]
                            ),
                        },
                    });
                }
            }
        }
        let k_des = spec.stiffness.matrix().map_err(|cause| Error::Field {
            path: path.clone(),
            cause,
        })?;
        Ok(Self {
            path,
            spec,
            table,
            robot,
            chain,
            k_des,
        })
    }

    /// The URDF path, resolved against the scenario file's folder.
    pub fn urdf_path(&self) -> PathBuf {
        resolve(&self.path, &self.spec.cell.urdf)
    }

    /// The kinematic cell: the chain twice, the bases, Σ_obj and Σ_T.
    pub fn cell(&self) -> DualArmCell {
        let s = &self.spec;
        DualArmCell {
            arm_a: self.chain.clone(),
            arm_b: self.chain.clone(),
            t_world_base_a: s.arm_a.base.isometry(),
            t_world_base_b: s.arm_b.base.isometry(),
            t_flange_obj: s.object.flange_to_object.isometry(),
            t_flange_tool: s.tool.flange_to_tool.isometry(),
        }
    }

    /// K_des from `[stiffness]` (Σ_obj), symmetric positive definite: checked at load, so this
    /// cannot fail.
    pub fn k_desired(&self) -> Matrix6 {
        self.k_des
    }

    /// The initial configuration `[q_A; q_B]`.
    pub fn q_init(&self) -> CellVector {
        dual_arm::join(
            &ArmVector::from_column_slice(&self.spec.arm_a.q_init),
            &ArmVector::from_column_slice(&self.spec.arm_b.q_init),
        )
    }

    /// The initial joint stiffness of both arms (diagonal of K_J).
    pub fn joint_stiffness(&self) -> CellVector {
        self.spec.joint_stiffness()
    }

    /// The unit hole axis in Σ_obj: where the controller plans the insertion.
    pub fn hole_axis(&self) -> Vector3<f64> {
        Vector3::ith(self.spec.object.hole_axis.index(), 1.0)
    }

    /// The physical hole: its frame in Σ_obj (`task.hole_*_error`), axis and radius.
    pub fn hole(&self) -> Hole {
        Hole::of(&self.spec)
    }

    /// The task's relative trajectory from the start pose `t_obj_tool` (the nominal hole's axis).
    pub fn trajectory(&self, t_obj_tool: &Isometry3<f64>) -> InsertionTrajectory {
        InsertionTrajectory::new(*t_obj_tool, self.hole_axis(), &self.spec.task)
    }

    /// The start configuration: `q_init` with arm B moved (by IK) so that the peg starts at the
    /// approach pose displaced by `task.misalignment_offset` and tilted by `misalignment_tilt`.
    pub fn start_configuration(&self, cell: &DualArmCell) -> Result<CellVector> {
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
        let (qa0, qb0) = dual_arm::split(&q);
        let qb = cdsim_controller::ik::solve(
            &cell.arm_b,
            &t_base_flange,
            &qb0,
            &qb0,
            &Default::default(),
            "arm B at the misaligned approach pose (task.misalignment_*)",
        )
        .map_err(|cause| Error::Field {
            path: self.path.clone(),
            cause,
        })?;
        Ok(dual_arm::join(&qa0, &qb))
    }
}

/// What the physics needs of every link that the kinematics does not check: a finite,
/// non-negative mass and inertia, and collision shapes of finite, positive size at finite origins
/// (parry asserts on a negative radius, rapier turns a NaN mass into NaN motion).
fn check_urdf_bodies(robot: &urdf_rs::Robot) -> Result<(), String> {
    let mut names = std::collections::BTreeSet::new();
    for link in &robot.links {
        let name = &link.name;
        if !names.insert(name.as_str()) {
            return Err(format!("link `{name}` is defined twice"));
        }
        let i = &link.inertial;
        let inertia = [
            i.inertia.ixx,
            i.inertia.ixy,
            i.inertia.ixz,
            i.inertia.iyy,
            i.inertia.iyz,
            i.inertia.izz,
        ];
        if !(i.mass.value.is_finite() && i.mass.value >= 0.0) {
            return Err(format!(
                "link `{name}`: mass {} must be finite and ≥ 0",
                i.mass.value
            ));
        }
        if inertia.iter().any(|v| !v.is_finite())
            || [i.inertia.ixx, i.inertia.iyy, i.inertia.izz]
                .iter()
                .any(|v| *v < 0.0)
        {
            return Err(format!(
                "link `{name}`: inertia {inertia:?} must be finite with diagonal ≥ 0"
            ));
        }
        let finite_origin =
            |o: &urdf_rs::Pose| o.xyz.0.iter().chain(o.rpy.0.iter()).all(|v| v.is_finite());
        if !finite_origin(&i.origin) {
            return Err(format!("link `{name}`: inertial origin is not finite"));
        }
        for (k, c) in link.collision.iter().enumerate() {
            let sizes: Vec<f64> = match &c.geometry {
                urdf_rs::Geometry::Box { size } => size.0.to_vec(),
                urdf_rs::Geometry::Cylinder { radius, length }
                | urdf_rs::Geometry::Capsule { radius, length } => vec![*radius, *length],
                urdf_rs::Geometry::Sphere { radius } => vec![*radius],
                urdf_rs::Geometry::Mesh { .. } => Vec::new(),
            };
            if sizes.iter().any(|v| !(v.is_finite() && *v > 0.0)) || !finite_origin(&c.origin) {
                return Err(format!(
                    "link `{name}`: collision {k}: sizes {sizes:?} must be finite and > 0, at a finite origin"
                ));
            }
        }
    }
    Ok(())
}

/// Resolves a path given in a scenario relative to the scenario file.
fn resolve(scenario: &Path, p: &Path) -> PathBuf {
    if p.is_absolute() {
        p.to_owned()
    } else {
        scenario.parent().unwrap_or(Path::new(".")).join(p)
    }
}

/// Sets `a.b.c` or `a.b[2]` in a TOML table, creating missing tables (the scenario's own parser
/// then refuses a path that is not one of its fields). An array element must exist.
pub fn set_path(
    root: &mut toml::Table,
    path: &str,
    value: toml::Value,
) -> std::result::Result<(), String> {
    let mut parts: Vec<&str> = path.split('.').collect();
    let last = parts.pop().ok_or("empty path")?;
    let mut table = root;
    for p in parts {
        if p.is_empty() || p.contains('[') {
            return Err(format!("{p:?} is not a table name"));
        }
        table = table
            .entry(p)
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .ok_or_else(|| format!("{p} is not a table"))?;
    }
    match last.split_once('[') {
        None if !last.is_empty() => {
            table.insert(last.to_owned(), value);
            Ok(())
        }
        None => Err("empty field name".into()),
        Some((name, index)) => {
            let i: usize = index
                .strip_suffix(']')
                .and_then(|s| s.parse().ok())
                .ok_or_else(|| format!("{last:?}: an index is written [i]"))?;
            let array = table
                .get_mut(name)
                .ok_or_else(|| {
                    format!("{name} is not set in the base scenario, so [{i}] cannot be")
                })?
                .as_array_mut()
                .ok_or_else(|| format!("{name} is not an array"))?;
            let len = array.len();
            let slot = array
                .get_mut(i)
                .ok_or_else(|| format!("{name} has {len} elements, no [{i}]"))?;
            *slot = value;
            Ok(())
        }
    }
}
