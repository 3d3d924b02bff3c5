//! The tables of a scenario file (TOML), as serde types and nothing else: what each field means,
//! its unit and its default. Every check of their values is in [`check`], called once by
//! [`crate::scenario::loaded::Scenario::load`], so every command rejects the same files with the same
//! message. Every table rejects unknown fields: a typo is an error naming the file and the field.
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
//!
//! [stiffness]                  # K_cd of the tool relative to the object, in Σ_obj
//! translational = [300.0, 300.0, 1000.0]                     # N/m
//! rotational = [30.0, 30.0, 30.0]                            # N·m/rad
//! ```
//!
//! `[controller]` is the controller crate's own
//! [`ControllerConfig`](cdsim_controller::controller::ControllerConfig).

/// Share of the hole depth the tip must reach for the insertion to count as complete (see
/// [`crate::events`]); a `task.depth` short of it is refused.
pub const COMPLETE_DEPTH_SHARE: f64 = 0.95;

use std::collections::BTreeMap;
use std::path::PathBuf;

use cdsim_controller::controller::ControllerConfig;
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use serde::{Deserialize, Serialize};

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

/// `[cell]`: the robot description both arms use unless their own table names another
/// (`[arm_a] urdf`, …), and where `package://` URIs lead.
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
    /// Where `package://NAME/…` mesh URIs lead: NAME → folder (relative to the scenario file).
    /// A package not named here is looked up in `ROS_PACKAGE_PATH`.
    #[serde(default)]
    pub packages: BTreeMap<String, PathBuf>,
}

fn default_base_link() -> String {
    "lwr_base_link".into()
}

fn default_flange_link() -> String {
    "lwr_flange".into()
}

/// How an arm's collision meshes become colliders.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq, Hash)]
#[serde(rename_all = "lowercase")]
pub enum CollisionMode {
    /// One convex hull per mesh: cheap, and closes the concavities (a hand's slot).
    #[default]
    Hull,
    /// Several convex pieces per mesh (parry's V-HACD): keeps the concavities, costs more.
    Decomposition,
}

/// `[arm_a]` / `[arm_b]`: one arm's robot, placement and start state.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ArmSpec {
    /// This arm's URDF (default `cell.urdf`), relative to the scenario file. Both arms may name
    /// one file: the two arms of a dual-arm robot.
    pub urdf: Option<PathBuf>,
    /// This arm's base link (default `cell.base_link`).
    pub base_link: Option<String>,
    /// This arm's flange link (default `cell.flange_link`).
    pub flange_link: Option<String>,
    /// Pose of the arm's base link in the world (z up).
    pub base: PoseSpec,
    /// Initial joint angles, rad (7); `cdsim place` solves them (it reads a file without them).
    #[serde(default)]
    pub q_init: Vec<f64>,
    /// Initial joint stiffness, N·m/rad (7), > 0.
    pub joint_stiffness: Vec<f64>,
    /// Values (rad or m) of the movable joints after the flange (a hand's fingers), which are
    /// held rigid there; a joint not named stays at 0 clamped into its limits.
    #[serde(default)]
    pub flange_fixed_joints: BTreeMap<String, f64>,
    /// Values of the movable joints outside the base → flange chain (a torso, a head), which
    /// are held rigid there; a joint not named stays at 0 clamped into its limits.
    #[serde(default)]
    pub fixed_joints: BTreeMap<String, f64>,
    /// How this arm's collision meshes become colliders.
    #[serde(default)]
    pub collision: CollisionMode,
}

impl ArmSpec {
    /// The arm's URDF, base and flange link: its own, else the cell's.
    pub fn robot<'a>(&'a self, cell: &'a CellSpec) -> (&'a std::path::Path, &'a str, &'a str) {
        (
            self.urdf.as_deref().unwrap_or(&cell.urdf),
            self.base_link.as_deref().unwrap_or(&cell.base_link),
            self.flange_link.as_deref().unwrap_or(&cell.flange_link),
        )
    }
}

/// `[object]`: the object frame Σ_obj on arm A's flange.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    /// `T_flange_obj`: Σ_obj (the hole mouth) in arm A's flange frame.
    pub flange_to_object: PoseSpec,
    /// The hole's axis in Σ_obj.
    pub hole_axis: HoleAxis,
    /// `T_world_obj`: where `cdsim place` puts the hole mouth (default: the shipped cells'
    /// mouth at world (0.52, 0, 0.65) m, the hole opening towards +x of the world, see
    /// [`ObjectSpec::world_pose`]). The run itself starts from `q_init`.
    pub world_pose: Option<PoseSpec>,
}

impl ObjectSpec {
    /// `T_world_obj` for placing the cell: `world_pose`, or the shipped cells' (the hole opening
    /// towards +x of the world, arm B's side).
    pub fn world_pose(&self) -> Isometry3<f64> {
        if let Some(p) = &self.world_pose {
            return p.isometry();
        }
        let (x, y, z) = (
            nalgebra::Vector3::x(),
            nalgebra::Vector3::y(),
            nalgebra::Vector3::z(),
        );
        // Columns: Σ_obj's axes in the world; the hole axis is +x of the world.
        let r = match self.hole_axis {
            HoleAxis::X => nalgebra::Matrix3::from_columns(&[x, -z, y]),
            HoleAxis::Y => nalgebra::Matrix3::from_columns(&[y, x, -z]),
            HoleAxis::Z => nalgebra::Matrix3::from_columns(&[-z, y, x]),
        };
        Isometry3::from_parts(
            Translation3::new(0.52, 0.0, 0.65),
            UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(r)),
        )
    }
}

/// `[tool]`: the tool frame Σ_T on arm B's flange.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ToolSpec {
    /// `T_flange_tool`: Σ_T (the peg tip, z along the peg) in arm B's flange frame.
    pub flange_to_tool: PoseSpec,
}

/// `[stiffness]`: the desired Cartesian stiffness K_cd of the tool relative to the object, in
/// Σ_obj. Either `matrix` (full 6×6, symmetric positive definite) or the two diagonals.
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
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
    /// Where the physical hole is off the hole the controller plans for: a shift of its mouth, m,
    /// along the two axes of Σ_obj perpendicular to the hole axis, in x, y, z order (hole along
    /// z: [x, y]; along x: [y, z]; along y: [x, z]).
    pub hole_position_error: [f64; 2],
    /// A tilt of the physical hole about the same two axes (about its mouth), rad.
    pub hole_orientation_error: [f64; 2],
    /// Start roll of the peg about the hole axis, rad (right-handed about the opening direction):
    /// what a rectangular peg's section is turned off its hole's at the start. The trajectory
    /// turns it back over the stroke; a round peg ignores it.
    pub misalignment_roll: f64,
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
            hole_position_error: [0.0, 0.0],
            hole_orientation_error: [0.0, 0.0],
            misalignment_roll: 0.0,
        }
    }
}

/// `[physics]`: integration and contact settings. The defaults hold the 0.2 mm radial clearance of
/// the default peg (tested in `tests/physics.rs`).
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct PhysicsSpec {
    /// Physics steps per control tick (each with one solver iteration). 1: the force peaks are
    /// within 2.6 % of 16 substeps' and the impulse within 1.4 % on hole_z (`cdsim converge`, the
    /// table in docs/physics.md).
    pub substeps: usize,
    /// The solver's unbiased passes per physics step (rapier's
    /// `num_internal_stabilization_iterations`): the only passes that solve friction, so a peg
    /// held by several frictional contacts at once needs more than one. 4 gives the uncertainty
    /// study's outcomes at a 0.25 ms step for 1.13–1.2× the cost of 1 (docs/results.md).
    pub stabilization_iterations: usize,
    /// Damping ratio ζ of the joint impedance (the paper's D_i). A negative value is accepted
    /// and is unstable on purpose: it exists to exercise the divergence handling.
    pub damping_ratio: f64,
    /// Friction coefficient of peg and hole (μ).
    pub friction: f64,
    /// Contact prediction distance, m (rapier's default 2 cm is far too coarse here; 0.5 mm is
    /// within 0.8 % of 4 mm on every contact metric, `cdsim converge`).
    pub prediction_distance: f64,
    /// Separation, m, within which a solver contact of the peg always reaches the solver; a
    /// farther one only when twice the bodies' relative travel in a step would reach it
    /// (`physics::contacts`). ≥ `prediction_distance` keeps every contact (rapier's own rule).
    pub active_contact_distance: f64,
    /// Natural frequency of contact softness, Hz; without it, from the clearance
    /// ([`PhysicsSpec::contact_frequency`]).
    pub contact_frequency_hz: Option<f64>,
    /// Damping ratio of contact softness.
    pub contact_damping_ratio: f64,
    /// Joint speed above which the simulation counts as diverged, rad/s.
    pub max_joint_speed: f64,
    /// Length units of the rapier world per metre (1000: millimetres). Only the physics works in
    /// them; everything it reports is SI. Metres (1) are what parry's f32 tolerances get wrong at
    /// millimetre clearances.
    pub length_unit: f64,
}

impl Default for PhysicsSpec {
    fn default() -> Self {
        Self {
            substeps: 1,
            stabilization_iterations: 1,
            damping_ratio: 0.7,
            friction: 0.4,
            prediction_distance: 0.0005,
            active_contact_distance: 0.00005,
            contact_frequency_hz: None,
            contact_damping_ratio: 1.0,
            max_joint_speed: 20.0,
            length_unit: 1000.0,
        }
    }
}

/// The contact softness's natural frequency at 0.2 mm radial clearance (the shipped Ø 20 mm
/// part's), Hz.
pub const CONTACT_FREQUENCY_HZ: f64 = 240.0;

impl PhysicsSpec {
    /// The natural frequency of the contact softness, Hz: `contact_frequency_hz` if given, else
    /// 240 Hz × √(0.2 mm / radial clearance) and at least 240 Hz. The soft contact's overlap
    /// under a force goes as 1/f², so this keeps it the same share of a clearance below 0.2 mm
    /// as at 0.2 mm (docs/physics.md, "Contacts at the board's tolerances").
    pub fn contact_frequency(&self, hole: &HoleSpec) -> f64 {
        self.contact_frequency_hz.unwrap_or_else(|| {
            let radial = 0.5 * hole.clearance;
            CONTACT_FREQUENCY_HZ * (0.0002 / radial).sqrt().max(1.0)
        })
    }
}

/// `[sensors]`: each channel of the controller's measurement as a robot's sensor reports it. A
/// channel's reading is `quantise(lowpass(x + b + w(t) + n))`: x the plant's true value, b a
/// constant bias per component drawn once from N(0, `bias`²), w a random walk whose increments
/// over dt are N(0, `drift`² dt), n white noise N(0, `noise`²) per control tick, the first-order
/// low-pass of cut-off `cutoff_hz` (none without it), and rounding to a multiple of `quantum` (none
/// at 0). Every draw comes from one generator seeded with `seed`: the same scenario and seed give
/// the same numbers. All zero (the default) is the exact value, bit for bit.
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SensorsSpec {
    /// Seed of the sensors' generator.
    pub seed: u64,
    /// Joint angles, rad.
    pub joint_angle: ChannelSpec,
    /// Joint velocities, rad/s.
    pub joint_velocity: ChannelSpec,
    /// The F/T sensor's force, N (each axis of the sensor's frame).
    pub force: ChannelSpec,
    /// The F/T sensor's torque, N·m.
    pub torque: ChannelSpec,
    /// The estimated external joint torques, N·m (what the joint torque sensors and the
    /// robot's model make of them).
    pub external_torque: ChannelSpec,
}

/// One channel of [`SensorsSpec`], in the channel's unit.
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ChannelSpec {
    /// Standard deviation of the white noise per control tick.
    pub noise: f64,
    /// Standard deviation of the constant bias drawn per component at the start.
    pub bias: f64,
    /// Random-walk drift: standard deviation of its increments per √s.
    pub drift: f64,
    /// Quantisation step (0: none).
    pub quantum: f64,
    /// First-order low-pass cut-off, Hz (none: unfiltered).
    pub cutoff_hz: Option<f64>,
}

impl ChannelSpec {
    /// True when the channel reports the exact value.
    pub fn is_exact(&self) -> bool {
        self.noise == 0.0
            && self.bias == 0.0
            && self.drift == 0.0
            && self.quantum == 0.0
            && self.cutoff_hz.is_none()
    }
}

impl SensorsSpec {
    /// True when every channel reports the exact value.
    pub fn is_exact(&self) -> bool {
        [
            &self.joint_angle,
            &self.joint_velocity,
            &self.force,
            &self.torque,
            &self.external_torque,
        ]
        .iter()
        .all(|c| c.is_exact())
    }
}

/// `[interface]`: how the controller and the robot talk, as through KUKA's FRI. The controller
/// runs every `control_period` (a multiple of the loop's tick, 1/`controller.rate_hz`: the
/// physics and the sensors' sampling); its command reaches the joints `latency` ticks later,
/// plus up to `jitter` ticks drawn uniformly per command; a command lost (with probability
/// `packet_loss`) or overtaken leaves the joints holding the last one that arrived, as FRI's
/// joint impedance mode does. The defaults are today's loop: every tick, at once, never lost.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct InterfaceSpec {
    /// The controller's period, s (none: every tick).
    pub control_period: Option<f64>,
    /// Ticks from the measurement the controller reads to its command acting on the joints.
    pub latency: u32,
    /// Extra ticks of delay, each command's drawn uniformly from 0..=jitter.
    pub jitter: u32,
    /// Probability that a command never arrives.
    pub packet_loss: f64,
    /// Seed of the link's draws (jitter and loss).
    pub seed: u64,
    /// What the measurement's joint velocity is.
    pub velocity: VelocitySource,
    /// Cut-off of the estimated velocity's low-pass, Hz (`velocity = "estimated"`).
    pub velocity_cutoff_hz: f64,
}

impl Default for InterfaceSpec {
    fn default() -> Self {
        Self {
            control_period: None,
            latency: 0,
            jitter: 0,
            packet_loss: 0.0,
            seed: 0,
            velocity: VelocitySource::Measured,
            velocity_cutoff_hz: 100.0,
        }
    }
}

impl InterfaceSpec {
    /// True when the link is today's at the loop's tick `dt`: every tick, at once, never lost.
    pub fn is_direct(&self, dt: f64) -> bool {
        self.period_ticks(dt) == 1
            && self.latency == 0
            && self.jitter == 0
            && self.packet_loss == 0.0
    }

    /// Ticks per control period at the loop's tick `dt` (1 without a period).
    pub fn period_ticks(&self, dt: f64) -> u64 {
        self.control_period
            .map_or(1, |p| ((p / dt).round() as u64).max(1))
    }
}

/// Where the measurement's joint velocity comes from.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum VelocitySource {
    /// The joints' velocity sensing, through `[sensors] joint_velocity`.
    #[default]
    Measured,
    /// A low-pass filtered difference of the measured angles
    /// ([`cdsim_controller::estimate::VelocityEstimator`]), as a driver of FRI computes it.
    Estimated,
    /// No velocity at all (FRI's own status).
    None,
}

/// The end of the peg that enters the hole.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum PegTip {
    /// A flat end face with a filleted edge of `edge_radius` (a rounded cylinder): it can wedge
    /// and jam at the mouth as real pegs do. Needs the millimetre world
    /// (`physics.length_unit = 1000`, the default): in metres parry's f32 contacts of it are wrong
    /// (docs/physics.md, "Contacts").
    #[default]
    Flat,
    /// A hemispherical end of the peg's radius (a capsule): self-centring.
    Round,
}

/// The peg's cross-section; the hole follows it with `hole.clearance` between them.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum Section {
    /// A circle of `diameter`.
    #[default]
    Round,
    /// A `width` × `height` rectangle, `width` along x_T and `height` along y_T; its hole's sides
    /// run along the two axes of Σ_obj after the hole axis in cyclic order (hole along z: width
    /// along x, height along y). Its edges are filleted by `edge_radius`; the hole's inner
    /// corners are sharp.
    Rectangular,
}

/// `[peg]`: a peg on arm B's flange, its tip at Σ_T, its axis along −z_T.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct PegSpec {
    /// `round` or `rectangular`.
    pub shape: Section,
    /// Diameter of a round peg, m.
    pub diameter: f64,
    /// Width (along x_T) of a rectangular peg, m.
    pub width: f64,
    /// Height (along y_T) of a rectangular peg, m.
    pub height: f64,
    /// Length, m.
    pub length: f64,
    /// Density, kg/m³ (steel).
    pub density: f64,
    /// `flat` or `round` (round: only for a round peg).
    pub tip: PegTip,
    /// Radius of the fillet on the flat tip's edge (and the base's; a rectangular peg's every
    /// edge), m.
    pub edge_radius: f64,
}

impl PegSpec {
    /// The section's half sizes across the axis, m: along x_T and y_T (a round peg: its radius
    /// twice).
    pub fn half_section(&self) -> [f64; 2] {
        match self.shape {
            Section::Round => [0.5 * self.diameter; 2],
            Section::Rectangular => [0.5 * self.width, 0.5 * self.height],
        }
    }

    /// The largest size across the axis, m: the diameter, or the rectangle's longer side (the
    /// lever of Whitney's wedging depth μ·d).
    pub fn across(&self) -> f64 {
        let [a, b] = self.half_section();
        2.0 * a.max(b)
    }
}

impl Default for PegSpec {
    fn default() -> Self {
        Self {
            shape: Section::Round,
            diameter: 0.020,
            width: 0.0,
            height: 0.0,
            length: 0.080,
            density: 7850.0,
            tip: PegTip::Flat,
            edge_radius: 0.0005,
        }
    }
}

/// `[hole]`: a block with a hole of the peg's section on arm A's flange; the hole opens towards
/// +axis of Σ_obj at its origin and runs `depth` along −axis.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct HoleSpec {
    /// Diametral clearance (hole diameter − peg diameter; a rectangular hole: each side − the
    /// peg's), m: half of it on each side.
    pub clearance: f64,
    /// Depth of the hole, m.
    pub depth: f64,
    /// Edge of the (square-ish) block across the hole axis, m.
    pub block_width: f64,
    /// Material under the bottom of the hole, m.
    pub bottom: f64,
    /// Number of flat segments of a round hole's wall (a regular polygon inscribed-radius = hole
    /// radius).
    pub segments: usize,
    /// Width of a 45° chamfer at the mouth (on every side of a rectangular hole), m (0: none).
    pub chamfer: f64,
    /// Density, kg/m³ (aluminium).
    pub density: f64,
}

impl Default for HoleSpec {
    fn default() -> Self {
        Self {
            clearance: 0.0004,
            depth: 0.040,
            block_width: 0.060,
            bottom: 0.020,
            segments: 32,
            chamfer: 0.0,
            density: 2700.0,
        }
    }
}

/// `[part]`: `nist = "round_8"` fills `[peg]` and `[hole]` from the NIST task board's table
/// (`scenario::parts`); a field given in `[peg]` or `[hole]` beside it wins, and the summary
/// names it.
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PartSpec {
    /// The board's part, by name.
    #[serde(default)]
    pub nist: Option<crate::scenario::parts::NistPart>,
    /// The `[peg]`/`[hole]` fields the file sets beside `nist` (filled at load).
    #[serde(skip)]
    pub overridden: Vec<String>,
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
    pub physics: PhysicsSpec,
    /// `[sensors]`: what the controller's measurement adds to the plant's true values (default:
    /// nothing, the exact values).
    #[serde(default)]
    pub sensors: SensorsSpec,
    /// `[interface]`: the controller's period, the command's latency, jitter and loss, and the
    /// velocity channel (default: every tick, at once, the measured velocity).
    #[serde(default)]
    pub interface: InterfaceSpec,
    /// Named bundles of `[sensors]` and `[interface]` values (`lwr4_fri`, `ati_mini45`),
    /// filled in where the file leaves a field out ([`crate::scenario::presets`]).
    #[serde(default)]
    pub presets: Vec<crate::scenario::presets::Preset>,
    /// `[part]`: a named part that fills `[peg]` and `[hole]`.
    #[serde(default)]
    pub part: PartSpec,
    #[serde(default)]
    pub peg: PegSpec,
    #[serde(default)]
    pub hole: HoleSpec,
}

/// `[controller]`: which controller runs (`kind`, default `cds`: the paper's), the paper's
/// controller's gains (every field of [`ControllerConfig`]; its `rate_hz` is the cell's control
/// rate for every controller) and, as sub-tables `[controller.<kind>]`, each other kind's own
/// parameters, which that kind's constructor checks
/// ([`crate::run::controllers::Registration`]).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(try_from = "toml::Table")]
pub struct ControllerSpec {
    /// The registered kind that runs.
    pub kind: String,
    /// The paper's controller's table (and the control rate).
    pub cds: ControllerConfig,
    /// `[controller.<kind>]` tables, by kind.
    pub params: std::collections::BTreeMap<String, toml::Table>,
}

impl Default for ControllerSpec {
    fn default() -> Self {
        Self {
            kind: "cds".into(),
            cds: ControllerConfig::default(),
            params: Default::default(),
        }
    }
}

impl TryFrom<toml::Table> for ControllerSpec {
    type Error = String;

    fn try_from(mut t: toml::Table) -> Result<Self, String> {
        let kind = match t.remove("kind") {
            None => "cds".to_owned(),
            Some(toml::Value::String(s)) => s,
            Some(v) => return Err(format!("controller.kind: expected a string, got {v}")),
        };
        // The paper's table has no table-valued field: every sub-table is a kind's parameters.
        let kinds: Vec<String> = t
            .iter()
            .filter(|(_, v)| v.is_table())
            .map(|(k, _)| k.clone())
            .collect();
        let mut params = std::collections::BTreeMap::new();
        for k in kinds {
            if let Some(toml::Value::Table(p)) = t.remove(&k) {
                params.insert(k, p);
            }
        }
        let cds =
            ControllerConfig::deserialize(toml::Value::Table(t)).map_err(|e| e.to_string())?;
        Ok(Self { kind, cds, params })
    }
}

impl Serialize for ControllerSpec {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        #[derive(Serialize)]
        struct Flat<'a> {
            kind: &'a str,
            #[serde(flatten)]
            cds: &'a ControllerConfig,
            #[serde(flatten)]
            params: &'a std::collections::BTreeMap<String, toml::Table>,
        }
        Flat {
            kind: &self.kind,
            cds: &self.cds,
            params: &self.params,
        }
        .serialize(s)
    }
}
