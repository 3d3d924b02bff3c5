//! The peg and the hole block as convex pieces, in the frames the scenario names.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// `[peg]`: a round peg on arm B's flange, its tip at Σ_T, its axis along −z_T.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct PegSpec {
    /// Diameter, m.
    pub diameter: f64,
    /// Length, m.
    pub length: f64,
    /// Density, kg/m³ (steel).
    pub density: f64,
}

impl Default for PegSpec {
    fn default() -> Self {
        Self {
            diameter: 0.020,
            length: 0.080,
            density: 7850.0,
        }
    }
}

/// `[hole]`: a block with a round hole on arm A's flange; the hole opens towards +axis of Σ_obj
/// at its origin and runs `depth` along −axis.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct HoleSpec {
    /// Diametral clearance (hole diameter − peg diameter), m.
    pub clearance: f64,
    /// Depth of the hole, m.
    pub depth: f64,
    /// Edge of the (square-ish) block across the hole axis, m.
    pub block_width: f64,
    /// Material under the bottom of the hole, m.
    pub bottom: f64,
    /// Number of flat segments of the hole wall (a regular polygon inscribed-radius = hole radius).
    pub segments: usize,
    /// Width of a 45° chamfer at the mouth, m (0: none).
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

/// A cuboid piece: half extents and pose in the frame of its owner.
#[derive(Clone, Copy, Debug)]
pub struct Piece {
    pub half_extents: Vector3<f64>,
    pub pose: Isometry3<f64>,
}

/// Hole radius (m).
pub fn hole_radius(peg: &PegSpec, hole: &HoleSpec) -> f64 {
    0.5 * (peg.diameter + hole.clearance)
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

/// The block as cuboids in Σ_obj: `segments` wall wedges whose inner faces are the hole wall,
/// a bottom plate, and (optionally) chamfer wedges tilted 45° at the mouth.
pub fn hole_pieces(peg: &PegSpec, hole: &HoleSpec, axis: usize) -> Vec<Piece> {
    let r = hole_radius(peg, hole);
    let outer = 0.5 * hole.block_width;
    let n = hole.segments as f64;
    let e = Vector3::ith(axis, 1.0);
    let mut pieces = Vec::new();
    let wall_depth = hole.depth - hole.chamfer;
    let thickness = outer - r;
    for i in 0..hole.segments {
        let theta = std::f64::consts::TAU * i as f64 / n;
        let frame = wedge_frame(axis, theta);
        let half_width = outer * (std::f64::consts::PI / n).tan() * 1.02;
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
            // A 45° slab whose inner face runs from radius r + chamfer at the mouth to r at depth
            // chamfer.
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

/// Vertices of the peg as a regular `sides`-gon prism in Σ_T, circumscribing the nominal
/// diameter's circle from outside by less than 0.2 % (the flats sit at r·cos(π/sides)): tip face at
/// z = 0, base at z = −length.
pub fn peg_prism_points(peg: &PegSpec, sides: usize) -> Vec<rapier3d::prelude::Vector> {
    let r = 0.5 * peg.diameter;
    let mut pts = Vec::with_capacity(2 * sides);
    for z in [0.0, -peg.length] {
        for i in 0..sides {
            let a = std::f64::consts::TAU * i as f64 / sides as f64;
            pts.push(rapier3d::prelude::Vector::new(
                (r * a.cos()) as f32,
                (r * a.sin()) as f32,
                z as f32,
            ));
        }
    }
    pts
}
