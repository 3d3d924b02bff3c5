//! A URDF's collision meshes as convex pieces: the URI resolved (`package://`, `file://`, a
//! path), the file read by the loader rapier3d-urdf's own mesh features use
//! (`rapier3d-meshloader` over `mesh-loader`: STL, OBJ, DAE), `<mesh scale>` applied, and each
//! mesh turned into one convex hull or a convex decomposition (V-HACD), cached on disk by the
//! file's content hash and the options. A mesh that cannot be found or read is an error that
//! names the URI and every place looked, never a link without a collider.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rapier3d::prelude::{MeshConverter, SharedShape, Vector};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::scenario::tables::CollisionMode;

/// Bumped when the cached pieces change meaning: old entries are then never read.
const CACHE_VERSION: u32 = 1;

/// One convex piece of a mesh: vertices (m, in the collision element's frame, `<mesh scale>`
/// applied) and the hull's triangles.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ConvexPiece {
    pub points: Vec<[f32; 3]>,
    pub triangles: Vec<[u32; 3]>,
}

/// A collision mesh of a link as the physics uses it.
#[derive(Clone, Debug)]
pub struct CollisionMesh {
    /// The URI as the URDF wrote it.
    pub uri: String,
    /// The file it resolved to.
    pub file: PathBuf,
    /// Its convex pieces (one for a hull).
    pub pieces: Vec<ConvexPiece>,
    /// Whether the pieces came from the disk cache.
    pub cached: bool,
}

impl CollisionMesh {
    /// Vertices over all pieces.
    pub fn vertex_count(&self) -> usize {
        self.pieces.iter().map(|p| p.points.len()).sum()
    }
}

/// Where URIs lead: the URDF's folder, the scenario's `[cell] packages`, `ROS_PACKAGE_PATH`.
#[derive(Clone, Debug)]
pub struct MeshResolver {
    pub urdf_dir: PathBuf,
    /// `package` name → folder, already resolved against the scenario file.
    pub packages: BTreeMap<String, PathBuf>,
    /// The folders of `ROS_PACKAGE_PATH`.
    pub ros_package_path: Vec<PathBuf>,
}

impl MeshResolver {
    /// A resolver reading `ROS_PACKAGE_PATH` from the environment.
    pub fn new(urdf_dir: &Path, packages: BTreeMap<String, PathBuf>) -> Self {
        let ros_package_path = std::env::var_os("ROS_PACKAGE_PATH")
            .map(|v| std::env::split_paths(&v).collect())
            .unwrap_or_default();
        Self {
            urdf_dir: urdf_dir.to_owned(),
            packages,
            ros_package_path,
        }
    }

    /// The file `uri` names, or every place looked.
    pub fn resolve(&self, uri: &str) -> Result<PathBuf, Vec<PathBuf>> {
        let candidates: Vec<PathBuf> = if let Some(rest) = uri.strip_prefix("package://") {
            let (name, tail) = rest.split_once('/').unwrap_or((rest, ""));
            let mut c: Vec<PathBuf> = self
                .packages
                .get(name)
                .map(|dir| dir.join(tail))
                .into_iter()
                .collect();
            for dir in &self.ros_package_path {
                c.push(dir.join(name).join(tail));
                if dir.file_name().is_some_and(|f| f == name) {
                    c.push(dir.join(tail));
                }
            }
            c
        } else if let Some(abs) = uri.strip_prefix("file://") {
            vec![PathBuf::from(abs)]
        } else {
            vec![self.urdf_dir.join(uri)]
        };
        candidates
            .iter()
            .find(|p| p.is_file())
            .cloned()
            .ok_or(candidates)
    }
}

/// The folder of the mesh cache: `CDSIM_CACHE_DIR`, else `$XDG_CACHE_HOME/cdsim`, else
/// `~/.cache/cdsim`; `meshes/` in it.
pub fn cache_dir() -> Option<PathBuf> {
    let base = std::env::var_os("CDSIM_CACHE_DIR")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("XDG_CACHE_HOME").map(|d| PathBuf::from(d).join("cdsim")))
        .or_else(|| std::env::var_os("HOME").map(|d| PathBuf::from(d).join(".cache/cdsim")))?;
    Some(base.join("meshes"))
}

/// The convex pieces of the mesh file `file` scaled by `scale`, from the cache in `cache` (if
/// any) or computed and stored there. The error is the reason in words.
pub fn convex_pieces(
    file: &Path,
    scale: [f64; 3],
    mode: CollisionMode,
    cache: Option<&Path>,
) -> Result<(Vec<ConvexPiece>, bool), String> {
    let bytes = std::fs::read(file).map_err(|e| format!("cannot read: {e}"))?;
    let mut h = Sha256::new();
    h.update(CACHE_VERSION.to_le_bytes());
    h.update(format!("{mode:?}").as_bytes());
    for s in scale {
        h.update(s.to_le_bytes());
    }
    // The loader picks the format by extension: part of what the bytes mean.
    h.update(
        file.extension()
            .map(|e| e.to_string_lossy().to_lowercase())
            .unwrap_or_default()
            .as_bytes(),
    );
    h.update(&bytes);
    let key: String = h.finalize().iter().map(|b| format!("{b:02x}")).collect();
    let entry = cache.map(|d| d.join(format!("{key}.json")));
    if let Some(pieces) = entry
        .as_ref()
        .and_then(|e| std::fs::read(e).ok())
        .and_then(|t| serde_json::from_slice::<Vec<ConvexPiece>>(&t).ok())
    {
        return Ok((pieces, true));
    }
    let pieces = compute(file, scale, mode)?;
    if let (Some(dir), Some(entry)) = (cache, &entry) {
        // A cache that cannot be written costs time, not correctness: no error.
        // Unique per process and call: two threads may store the same mesh at once.
        static WRITES: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let n = WRITES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let tmp = dir.join(format!("{key}.{}.{n}.tmp", std::process::id()));
        let written = std::fs::create_dir_all(dir)
            .and_then(|_| std::fs::write(&tmp, serde_json::to_vec(&pieces).unwrap_or_default()))
            .and_then(|_| std::fs::rename(&tmp, entry));
        if written.is_err() {
            let _ = std::fs::remove_file(&tmp);
        }
    }
    Ok((pieces, false))
}

/// Loads `file` and converts every mesh in it.
fn compute(file: &Path, scale: [f64; 3], mode: CollisionMode) -> Result<Vec<ConvexPiece>, String> {
    let converter = match mode {
        CollisionMode::Hull => MeshConverter::ConvexHull,
        CollisionMode::Decomposition => MeshConverter::ConvexDecomposition,
    };
    let scale = Vector::new(scale[0] as f32, scale[1] as f32, scale[2] as f32);
    let loaded = rapier3d_meshloader::load_from_path(file, &converter, scale)
        .map_err(|e| format!("cannot load: {e}"))?;
    let mut pieces = Vec::new();
    for (i, shape) in loaded.into_iter().enumerate() {
        let shape = shape.map_err(|e| format!("mesh {i}: {e}"))?;
        collect(&shape.shape, &shape.pose, &mut pieces);
    }
    if pieces.is_empty() {
        return Err("holds no triangles".into());
    }
    Ok(pieces)
}

/// The convex pieces of `shape` (a polyhedron or a compound of them) at `pose`.
fn collect(shape: &SharedShape, pose: &rapier3d::prelude::Pose, out: &mut Vec<ConvexPiece>) {
    if let Some(c) = shape.as_convex_polyhedron() {
        let (points, triangles) = c.to_trimesh();
        out.push(ConvexPiece {
            points: points
                .iter()
                .map(|p| {
                    let q = pose.transform_point(Vector::new(p.x, p.y, p.z));
                    [q.x, q.y, q.z]
                })
                .collect(),
            triangles,
        });
    } else if let Some(compound) = shape.as_compound() {
        for (p, s) in compound.shapes() {
            collect(s, &(*pose * *p), out);
        }
    }
}

/// A piece as a parry shape in world units (`per_metre` lengths), or `None` when it is flat.
pub fn piece_shape(piece: &ConvexPiece, per_metre: f64) -> Option<SharedShape> {
    let s = per_metre as f32;
    let points = piece
        .points
        .iter()
        .map(|p| Vector::new(p[0] * s, p[1] * s, p[2] * s))
        .collect();
    SharedShape::convex_mesh(points, &piece.triangles)
}
