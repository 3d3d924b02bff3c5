//! What a recording shows that does not move: both arms' collision primitives (from the URDF the
//! scenario read), the block and the peg (built by [`crate::scene`], as the physics builds them),
//! the frames' axes, and the colours of the per-tick shapes.

use std::path::Path;

use cdsim_controller::stiffness::ellipse::Plane;
use nalgebra::{Isometry3, Translation3, Vector3};
use rerun::RecordingStream;

use super::to_rerun::{BLOCK, BLUE, DARK, GREY, ORANGE, PEG, RED, quat, transform, v3};
use crate::error::{Error, Result};
use crate::scenario::loaded::Scenario;
use crate::scenario::robot::{self, ArmModel};
use crate::scenario::scene;

/// Entity names of the two arms.
pub const ARM: [&str; 2] = ["arm_a", "arm_b"];

/// Logs the static scene of `scenario` into `rec` (`file` names the recording in errors).
pub fn log_static(rec: &RecordingStream, file: &Path, scenario: &Scenario) -> Result<()> {
    let err = |e: rerun::RecordingStreamError| Error::record(file, e);
    rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())
        .map_err(err)?;
    // What the run is, for whoever opens the file: the scenario's name, description and file.
    rec.log_static(
        "scenario",
        &rerun::TextDocument::new(format!(
            "# {}\n\n{}\n\nscenario file: `{}`\n",
            scenario.spec().name,
            scenario.spec().description,
            scenario.path.display()
        ))
        .with_media_type(rerun::MediaType::markdown()),
    )
    .map_err(err)?;
    for (arm, model) in ARM.iter().zip(&scenario.arms) {
        for (name, i, rel) in model.hangs() {
            let Some(link) = model.link(&name) else {
                continue;
            };
            // Logged under the chain link it moves with (the entity whose pose is recorded).
            let chain_link = &model.chain.links[i].name;
            let base = if *chain_link == name {
                format!("world/{arm}/{name}")
            } else {
                format!("world/{arm}/{chain_link}/{name}")
            };
            log_link(rec, &base, &rel, model, link).map_err(err)?;
        }
    }
    for f in &scenario.fixtures {
        let model = &scenario.arms[f.model];
        if let Some(link) = model.link(&f.link) {
            let base = format!("world/fixtures/{}", f.link);
            log_link(rec, &base, &f.t_world_link, model, link).map_err(err)?;
        }
    }
    let axes =
        rerun::Arrows3D::from_vectors([[0.03, 0.0, 0.0], [0.0, 0.03, 0.0], [0.0, 0.0, 0.03]])
            .with_colors([[255, 0, 0, 255], [0, 200, 0, 255], [0, 0, 255, 255]]);
    rec.log_static("world/object/axes", &axes).map_err(err)?;
    rec.log_static("world/tool/axes", &axes).map_err(err)?;
    log_parts(rec, scenario).map_err(err)?;
    // Colours are static; the shapes themselves are sent as columns.
    rec.log_static(
        "world/stiffness/desired",
        &rerun::Ellipsoids3D::update_fields().with_colors([RED]),
    )
    .map_err(err)?;
    rec.log_static(
        "world/stiffness/realised",
        &rerun::Ellipsoids3D::update_fields().with_colors([DARK]),
    )
    .map_err(err)?;
    for plane in Plane::ALL {
        rec.log_static(
            format!("ellipses/{}/realised", plane.name()),
            &rerun::LineStrips2D::update_fields().with_colors([DARK]),
        )
        .map_err(err)?;
    }
    rec.log_static(
        "world/contacts",
        &rerun::Arrows3D::update_fields().with_colors([ORANGE]),
    )
    .map_err(err)?;
    rec.log_static(
        "world/ft",
        &rerun::Arrows3D::update_fields().with_colors([BLUE]),
    )
    .map_err(err)
}

/// The block where it physically is (`task.hole_*_error` off Σ_obj) and the peg on the tool.
fn log_parts(rec: &RecordingStream, scenario: &Scenario) -> rerun::RecordingStreamResult<()> {
    let s = &scenario.spec();
    // The block where it physically is (`task.hole_*_error` off Σ_obj).
    let t_obj_hole = scenario.hole().t_obj_hole;
    let pieces: Vec<scene::Piece> = scene::hole_pieces(&s.peg, &s.hole, s.object.hole_axis.index())
        .into_iter()
        .map(|p| scene::Piece {
            pose: t_obj_hole * p.pose,
            ..p
        })
        .collect();
    rec.log_static(
        "world/object/block",
        &rerun::Boxes3D::from_centers_and_half_sizes(
            pieces.iter().map(|p| v3(&p.pose.translation.vector)),
            pieces.iter().map(|p| v3(&p.half_extents)),
        )
        .with_quaternions(pieces.iter().map(|p| quat(&p.pose.rotation)))
        .with_colors([BLOCK]),
    )?;
    let peg = scene::peg_shape(&s.peg);
    let centre = peg.t_tool_centre.translation.vector;
    match peg.profile {
        scene::PegProfile::Capsule {
            radius,
            half_height,
        } => {
            // Rerun's capsule runs along +z from its origin between the two hemisphere centres.
            let start = centre - Vector3::z() * half_height;
            rec.log_static(
                "world/tool/peg",
                &rerun::Capsules3D::from_lengths_and_radii(
                    [(2.0 * half_height) as f32],
                    [radius as f32],
                )
                .with_translations([v3(&start)])
                .with_colors([PEG]),
            )
        }
        scene::PegProfile::RoundCylinder {
            radius,
            half_height,
            ..
        } => rec.log_static(
            "world/tool/peg",
            &rerun::Cylinders3D::from_lengths_and_radii(
                [(2.0 * half_height) as f32],
                [radius as f32],
            )
            .with_centers([v3(&centre)])
            .with_colors([PEG]),
        ),
        scene::PegProfile::RoundCuboid { half_extents, .. } => rec.log_static(
            "world/tool/peg",
            &rerun::Boxes3D::from_centers_and_half_sizes([v3(&centre)], [v3(&half_extents)])
                .with_colors([PEG]),
        ),
    }
}

/// The collision shapes of `link`, at `t` in the frame of the entity `base`: primitives as the
/// URDF gives them, meshes as the physics' convex pieces.
fn log_link(
    rec: &RecordingStream,
    base: &str,
    t: &Isometry3<f64>,
    model: &ArmModel,
    link: &urdf_rs::Link,
) -> rerun::RecordingStreamResult<()> {
    for (i, c) in link.collision.iter().enumerate() {
        let origin = t * robot::origin(&c.origin);
        let p = format!("{base}/geom_{i}");
        match model.meshes.get(&(link.name.clone(), i)) {
            Some(mesh) => {
                rec.log_static(p.as_str(), &transform(&origin))?;
                for (k, piece) in mesh.pieces.iter().enumerate() {
                    rec.log_static(
                        format!("{p}/piece_{k}"),
                        &rerun::Mesh3D::new(piece.points.iter().copied())
                            .with_triangle_indices(piece.triangles.iter().copied())
                            .with_albedo_factor(GREY),
                    )?;
                }
            }
            None => log_geometry(rec, &p, &origin, &c.geometry)?,
        }
    }
    Ok(())
}

/// One URDF collision primitive at `origin` in its link's frame.
fn log_geometry(
    rec: &RecordingStream,
    path: &str,
    origin: &Isometry3<f64>,
    geometry: &urdf_rs::Geometry,
) -> rerun::RecordingStreamResult<()> {
    match geometry {
        urdf_rs::Geometry::Capsule { radius, length } => {
            let t = origin * Translation3::new(0.0, 0.0, -0.5 * length);
            rec.log_static(path, &transform(&t))?;
            rec.log_static(
                path,
                &rerun::Capsules3D::from_lengths_and_radii([*length as f32], [*radius as f32])
                    .with_colors([GREY]),
            )
        }
        urdf_rs::Geometry::Cylinder { radius, length } => {
            rec.log_static(path, &transform(origin))?;
            rec.log_static(
                path,
                &rerun::Cylinders3D::from_lengths_and_radii([*length as f32], [*radius as f32])
                    .with_colors([GREY]),
            )
        }
        urdf_rs::Geometry::Sphere { radius } => {
            rec.log_static(path, &transform(origin))?;
            rec.log_static(
                path,
                &rerun::Ellipsoids3D::from_radii([*radius as f32]).with_colors([GREY]),
            )
        }
        urdf_rs::Geometry::Box { size } => {
            rec.log_static(path, &transform(origin))?;
            rec.log_static(
                path,
                &rerun::Boxes3D::from_half_sizes([[
                    size.0[0] as f32 / 2.0,
                    size.0[1] as f32 / 2.0,
                    size.0[2] as f32 / 2.0,
                ]])
                .with_colors([GREY]),
            )
        }
        urdf_rs::Geometry::Mesh { .. } => Ok(()),
    }
}
