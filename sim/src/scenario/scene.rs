//! The peg and the hole block as shapes, in the frames the scenario names: built once here and
//! used by the physics (colliders), the recorder (drawings) and the insertion events (where the
//! tip is relative to the hole).

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

use crate::scenario::tables::{HoleSpec, PegSpec, PegTip, ScenarioSpec, Section, TaskSpec};

/// A cuboid piece: half extents and pose in the frame of its owner.
#[derive(Clone, Copy, Debug)]
pub struct Piece {
    pub half_extents: Vector3<f64>,
    pub pose: Isometry3<f64>,
}

/// Hole radius (m); a rectangular hole's half sizes are [`hole_half_section`].
pub fn hole_radius(peg: &PegSpec, hole: &HoleSpec) -> f64 {
    0.5 * (peg.diameter + hole.clearance)
}

/// The hole's half sizes across its axis (m), along the two axes of Σ_obj after the hole axis in
/// cyclic order: the peg's half section plus half the clearance on each side.
pub fn hole_half_section(peg: &PegSpec, hole: &HoleSpec) -> [f64; 2] {
    peg.half_section().map(|h| h + 0.5 * hole.clearance)
}

/// The physical hole, built once from the scenario and used by the world, the events, the
/// recorder and the metrics: where it is in Σ_obj, its axis and its size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hole {
    /// `T_obj_hole`: the mouth's frame in Σ_obj, off the nominal one by `task.hole_*_error`.
    pub t_obj_hole: Isometry3<f64>,
    /// Index in Σ_obj of the nominal hole axis (`object.hole_axis`).
    pub axis_index: usize,
    /// The physical hole's unit axis in Σ_obj (opening direction).
    pub axis_obj: Vector3<f64>,
    /// Radius (m); a rectangular hole's smaller half side.
    pub radius: f64,
    /// A rectangular hole (its section's roll about the axis is defined).
    pub rectangular: bool,
    /// Depth (m).
    pub depth: f64,
}

/// A force split along the hole axis and across it (N).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ForceSplit {
    /// Along the hole axis (positive out of the hole).
    pub axial: f64,
    /// The magnitude across the axis.
    pub lateral: f64,
}

impl Hole {
    /// The hole of a scenario's tables.
    pub fn of(spec: &ScenarioSpec) -> Self {
        let axis_index = spec.object.hole_axis.index();
        let t_obj_hole = t_obj_hole(&spec.task, axis_index);
        Self {
            t_obj_hole,
            axis_index,
            axis_obj: t_obj_hole.rotation * Vector3::ith(axis_index, 1.0),
            radius: {
                let [a, b] = hole_half_section(&spec.peg, &spec.hole);
                a.min(b)
            },
            rectangular: spec.peg.shape == Section::Rectangular,
            depth: spec.hole.depth,
        }
    }

    /// The hole's axis in the world, with Σ_obj at `t_world_obj`.
    pub fn axis_world(&self, t_world_obj: &Isometry3<f64>) -> Vector3<f64> {
        t_world_obj.rotation * self.axis_obj
    }

    /// `force` (world) along and across the hole's axis, with Σ_obj at `t_world_obj`.
    pub fn split(&self, force: &Vector3<f64>, t_world_obj: &Isometry3<f64>) -> ForceSplit {
        let axis = self.axis_world(t_world_obj);
        let axial = force.dot(&axis);
        ForceSplit {
            axial,
            lateral: (force - axis * axial).norm(),
        }
    }
}

/// Rotation whose columns are (radial, tangential, axis) around the hole axis `a` of Σ_obj.
fn wedge_frame(axis: usize, theta: f64) -> Rotation3<f64> {
    let e = Vector3::ith(axis, 1.0);
    let u = Vector3::ith((axis + 1) % 3, 1.0);
    let v = Vector3::ith((axis + 2) % 3, 1.0);
    let radial = u * theta.cos() + v * theta.sin();
    let tangential = -u * theta.sin() + v * theta.cos();
    Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[radial, tangential, e]))
}

/// One flat side of the hole wall: its frame (radial, tangential, axis), the distance of its face
/// from the axis and the half width of its pieces along it.
struct Side {
    frame: Rotation3<f64>,
    offset: f64,
    half_width: f64,
}

/// The hole's wall faces: `segments` wedges of a round hole, or a rectangular hole's four sides
/// (whose pieces run the block's full width and overlap in its corners).
fn sides(peg: &PegSpec, hole: &HoleSpec, axis: usize, outer: f64) -> Vec<Side> {
    match peg.shape {
        Section::Round => {
            let r = hole_radius(peg, hole);
            let n = hole.segments as f64;
            (0..hole.segments)
                .map(|i| Side {
                    frame: wedge_frame(axis, std::f64::consts::TAU * i as f64 / n),
                    offset: r,
                    half_width: outer * (std::f64::consts::PI / n).tan() * 1.02,
                })
                .collect()
        }
        Section::Rectangular => {
            let [a, b] = hole_half_section(peg, hole);
            [(0.0, a), (0.5, b), (1.0, a), (1.5, b)]
                .into_iter()
                .map(|(turns, offset)| Side {
                    frame: wedge_frame(axis, std::f64::consts::PI * turns),
                    offset,
                    half_width: outer,
                })
                .collect()
        }
    }
}

/// The block as cuboids in Σ_obj: the wall pieces whose inner faces are the hole wall (a round
/// hole's `segments` wedges, a rectangular hole's four sides), a bottom plate, and (optionally)
/// chamfer slabs tilted 45° at the mouth.
pub fn hole_pieces(peg: &PegSpec, hole: &HoleSpec, axis: usize) -> Vec<Piece> {
    let outer = 0.5 * hole.block_width;
    let e = Vector3::ith(axis, 1.0);
    let mut pieces = Vec::new();
    let wall_depth = hole.depth - hole.chamfer;
    for Side {
        frame,
        offset: r,
        half_width,
    } in sides(peg, hole, axis, outer)
    {
        let thickness = outer - r;
        let centre = frame * Vector3::new(r + 0.5 * thickness, 0.0, 0.0)
            - e * (hole.chamfer + 0.5 * wall_depth);
        pieces.push(Piece {
            half_extents: Vector3::new(0.5 * thickness, half_width, 0.5 * wall_depth),
            pose: Isometry3::from_parts(
                Translation3::from(centre),
                UnitQuaternion::from_rotation_matrix(&frame),
            ),
        });
        if hole.chamfer > 0.0 {
            // A 45° slab whose inner face runs from r + chamfer off the axis at the mouth to r at
            // depth chamfer.
            let c = hole.chamfer;
            let tilt = Rotation3::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_4);
            let slab_frame = frame * tilt;
            let half_thick = 0.5 * thickness * std::f64::consts::FRAC_1_SQRT_2;
            let face_mid = frame * Vector3::new(r + 0.5 * c, 0.0, 0.0) - e * (0.5 * c);
            let normal_out = slab_frame * Vector3::x();
            pieces.push(Piece {
                half_extents: Vector3::new(
                    half_thick,
                    half_width,
                    0.5 * c * std::f64::consts::SQRT_2,
                ),
                pose: Isometry3::from_parts(
                    Translation3::from(face_mid + normal_out * half_thick),
                    UnitQuaternion::from_rotation_matrix(&slab_frame),
                ),
            });
            // The wall around the chamfer, from the top face down to the wall below it.
            let top = outer - (r + c);
            pieces.push(Piece {
                half_extents: Vector3::new(0.5 * top, half_width, 0.5 * c),
                pose: Isometry3::from_parts(
                    Translation3::from(
                        frame * Vector3::new(r + c + 0.5 * top, 0.0, 0.0) - e * (0.5 * c),
                    ),
                    UnitQuaternion::from_rotation_matrix(&frame),
                ),
            });
        }
    }
    let u = (axis + 1) % 3;
    let v = (axis + 2) % 3;
    let mut half = Vector3::zeros();
    half[u] = outer;
    half[v] = outer;
    half[axis] = 0.5 * hole.bottom;
    pieces.push(Piece {
        half_extents: half,
        pose: Isometry3::from_parts(
            Translation3::from(-e * (hole.depth + 0.5 * hole.bottom)),
            UnitQuaternion::identity(),
        ),
    });
    pieces
}

/// The peg's shape, centred on its axis: a capsule (round tip) or a rounded cylinder (flat tip).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PegProfile {
    /// Cylinder with a hemisphere of `radius` at each end; `half_height` is half the distance
    /// between the two hemisphere centres.
    Capsule { radius: f64, half_height: f64 },
    /// Cylinder of `radius` and `half_height` (outer sizes) whose edges are rounded by
    /// `edge_radius`: the Minkowski sum of a cylinder `edge_radius` smaller and a ball.
    RoundCylinder {
        radius: f64,
        half_height: f64,
        edge_radius: f64,
    },
    /// Cuboid of `half_extents` (outer sizes: x_T, y_T, the axis) whose edges are rounded by
    /// `edge_radius`.
    RoundCuboid {
        half_extents: Vector3<f64>,
        edge_radius: f64,
    },
}

/// The peg in Σ_T: its tip at the origin, its axis along −z_T.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PegShape {
    pub profile: PegProfile,
    /// Pose of the shape's centre in Σ_T (axis along z).
    pub t_tool_centre: Isometry3<f64>,
}

/// The peg of `[peg]`.
pub fn peg_shape(peg: &PegSpec) -> PegShape {
    let r = 0.5 * peg.diameter;
    let profile = match (peg.shape, peg.tip) {
        (Section::Rectangular, _) => PegProfile::RoundCuboid {
            half_extents: Vector3::new(0.5 * peg.width, 0.5 * peg.height, 0.5 * peg.length),
            edge_radius: peg.edge_radius,
        },
        (Section::Round, PegTip::Round) => PegProfile::Capsule {
            radius: r,
            half_height: 0.5 * peg.length - r,
        },
        (Section::Round, PegTip::Flat) => PegProfile::RoundCylinder {
            radius: r,
            half_height: 0.5 * peg.length,
            edge_radius: peg.edge_radius,
        },
    };
    PegShape {
        profile,
        t_tool_centre: Translation3::new(0.0, 0.0, -0.5 * peg.length).into(),
    }
}

/// Where the peg tip is relative to the hole.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TipState {
    /// Depth below the mouth along −axis (m).
    pub depth: f64,
    /// Distance from the hole axis (m).
    pub lateral: f64,
    /// Angle between the peg's axis and the hole's (rad).
    pub tilt: f64,
}

impl TipState {
    /// From the object and tool frames in the world; `axis` is the hole axis's index in Σ_obj.
    pub fn of(t_world_obj: &Isometry3<f64>, t_world_tool: &Isometry3<f64>, axis: usize) -> Self {
        let p = t_world_obj.inverse() * Point3::from(t_world_tool.translation.vector);
        let e = Vector3::ith(axis, 1.0);
        let along = p.coords.dot(&e);
        // The peg runs along −z_T, into the hole along −e: z_T against −e.
        let z_tool = t_world_obj.inverse_transform_vector(&(t_world_tool.rotation * Vector3::z()));
        TipState {
            depth: -along,
            lateral: (p.coords - e * along).norm(),
            tilt: z_tool.dot(&-e).clamp(-1.0, 1.0).acos(),
        }
    }
}

/// The roll of the tool's section about the hole axis, rad in (−π/2, π/2]: the angle from the
/// hole's first side axis (the axis of Σ_obj after the hole axis) to x_T projected across the
/// axis, right-handed about the opening direction. `t_hole_tool` is Σ_T in the hole's frame.
/// Half a turn maps a rectangle onto itself, hence the range.
pub fn roll(t_hole_tool: &Isometry3<f64>, axis: usize) -> f64 {
    let x = t_hole_tool.rotation * Vector3::x();
    let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
    let a = x[v].atan2(x[u]);
    let half = std::f64::consts::PI;
    if a > 0.5 * half {
        a - half
    } else if a <= -0.5 * half {
        a + half
    } else {
        a
    }
}

/// `T_obj_hole`: the physical hole's frame (its mouth, axes of Σ_obj) in Σ_obj, displaced by
/// `task.hole_position_error` and tilted by `task.hole_orientation_error` about the two axes
/// perpendicular to the hole axis `axis`, in x, y, z order. The identity without errors.
pub fn t_obj_hole(task: &TaskSpec, axis: usize) -> Isometry3<f64> {
    let mut perpendicular = (0..3).filter(|&i| i != axis);
    let (u, v) = match (perpendicular.next(), perpendicular.next()) {
        (Some(u), Some(v)) => (Vector3::ith(u, 1.0), Vector3::ith(v, 1.0)),
        _ => return Isometry3::identity(),
    };
    let [eu, ev] = task.hole_position_error;
    let [ru, rv] = task.hole_orientation_error;
    Isometry3::from_parts(
        Translation3::from(u * eu + v * ev),
        UnitQuaternion::from_scaled_axis(u * ru + v * rv),
    )
}
