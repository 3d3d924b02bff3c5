//! Section III's graphical metric: the translational stiffness projected on the xy, xz and yz
//! planes of Σ_obj, reduced to an ellipse by SVD.

use nalgebra::Matrix2;
use serde::Serialize;

use crate::Matrix6;

/// A coordinate plane of Σ_obj.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Plane {
    Xy,
    Xz,
    Yz,
}

impl Plane {
    /// All three planes, in the paper's order.
    pub const ALL: [Plane; 3] = [Plane::Xy, Plane::Xz, Plane::Yz];

    /// The two axis indices (i, j) spanning the plane.
    pub fn axes(self) -> (usize, usize) {
        match self {
            Plane::Xy => (0, 1),
            Plane::Xz => (0, 2),
            Plane::Yz => (1, 2),
        }
    }

    /// `"xy"`, `"xz"` or `"yz"`.
    pub fn name(self) -> &'static str {
        match self {
            Plane::Xy => "xy",
            Plane::Xz => "xz",
            Plane::Yz => "yz",
        }
    }
}

/// Ellipse of one plane projection K_ij.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PlaneEllipse {
    /// Which plane.
    pub plane: Plane,
    /// Major axis α_max = √E_max(K_ijᵀ K_ij) (N/m).
    pub alpha_max: f64,
    /// Minor axis α_min = √E_min(K_ijᵀ K_ij) (N/m).
    pub alpha_min: f64,
    /// Major-axis direction φ_ij = atan2(U_max,j, U_max,i) (rad), folded into (−π/2, π/2] since an
    /// axis has no sign.
    pub phi: f64,
}

/// The three projected ellipses of K's translational block (section III).
pub fn plane_ellipses(k: &Matrix6) -> [PlaneEllipse; 3] {
    Plane::ALL.map(|plane| plane_ellipse(k, plane))
}

/// One projected ellipse.
pub fn plane_ellipse(k: &Matrix6, plane: Plane) -> PlaneEllipse {
    let (i, j) = plane.axes();
    let kij = Matrix2::new(k[(i, i)], k[(i, j)], k[(j, i)], k[(j, j)]);
    let svd = kij.svd(true, false);
    let u = svd.u.expect("SVD was asked for U");
    let s = svd.singular_values;
    let (imax, imin) = if s[0] >= s[1] { (0, 1) } else { (1, 0) };
    let mut phi = u[(1, imax)].atan2(u[(0, imax)]);
    if phi > std::f64::consts::FRAC_PI_2 {
        phi -= std::f64::consts::PI;
    } else if phi <= -std::f64::consts::FRAC_PI_2 {
        phi += std::f64::consts::PI;
    }
    PlaneEllipse {
        plane,
        alpha_max: s[imax],
        alpha_min: s[imin],
        phi,
    }
}
