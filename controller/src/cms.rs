//! Common mode stiffness (paper Eq. 8): each arm's joint stiffness is a constant profile scaled
//! by one scalar, K_J = diag(K_scales,A · k_cms,1, K_scales,B · k_cms,2).

use crate::{ARM_DOF, ArmVector, CELL_DOF, CellVector, Error, Result, dual_arm, validate};

/// The LWR's joint-stiffness range (N·m/rad): every joint stays inside it.
pub const LWR_STIFFNESS_RANGE: (f64, f64) = (0.01, 5000.0);

/// Default profile, descending from base to flange as the paper asks (after Gomi & Kawato's
/// proximal-to-distal ordering of human joint stiffness): the first joint carries k_cms itself.
pub const DEFAULT_SCALES: [f64; ARM_DOF] = [1.0, 0.9, 0.75, 0.6, 0.45, 0.3, 0.2];

/// The CMS parametrisation of K_J: two profiles and the bounds of the two scalars.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CmsProfile {
    /// K_scales of arm A then arm B (dimensionless, > 0).
    pub scales: CellVector,
    /// Lower bound of k_cms (N·m/rad, at a joint of scale 1).
    pub k_min: f64,
    /// Upper bound of k_cms.
    pub k_max: f64,
}

impl Default for CmsProfile {
    fn default() -> Self {
        let s = ArmVector::from_column_slice(&DEFAULT_SCALES);
        Self {
            scales: dual_arm::join(&s, &s),
            k_min: 10.0,
            k_max: 5000.0,
        }
    }
}

impl CmsProfile {
    /// Builds and checks a profile: scales finite and > 0, `k_min ≤ k_max`, and every joint's
    /// stiffness inside [`LWR_STIFFNESS_RANGE`] over the whole k_cms range.
    pub fn new(scales_a: &[f64], scales_b: &[f64], k_min: f64, k_max: f64) -> Result<Self> {
        validate::length("k_scales_a", scales_a, ARM_DOF)?;
        validate::length("k_scales_b", scales_b, ARM_DOF)?;
        validate::positive("k_scales_a", scales_a)?;
        validate::positive("k_scales_b", scales_b)?;
        validate::positive("k_cms_bounds", &[k_min, k_max])?;
        if k_min > k_max {
            return Err(Error::Invalid {
                field: "k_cms_bounds".into(),
                message: format!("min {k_min} > max {k_max}"),
            });
        }
        let scales = dual_arm::join(
            &ArmVector::from_column_slice(scales_a),
            &ArmVector::from_column_slice(scales_b),
        );
        let (lo, hi) = LWR_STIFFNESS_RANGE;
        if scales.min() * k_min < lo || scales.max() * k_max > hi {
            return Err(Error::Invalid {
                field: "k_cms_bounds".into(),
                message: format!(
                    "joint stiffness would range over [{:.3}, {:.1}] N·m/rad, outside the LWR's [{lo}, {hi}]",
                    scales.min() * k_min,
                    scales.max() * k_max
                ),
            });
        }
        Ok(Self {
            scales,
            k_min,
            k_max,
        })
    }

    /// Eq. 8 integrated: K_J's diagonal for the two common-mode stiffnesses.
    pub fn joint_stiffness(&self, k_cms: &[f64; 2]) -> CellVector {
        CellVector::from_fn(|i, _| self.scales[i] * k_cms[i / ARM_DOF])
    }

    /// ∂K_J/∂k_cms,arm (Eq. 8): the arm's profile, zero on the other arm.
    pub fn scales_of(&self, arm: usize) -> CellVector {
        CellVector::from_fn(|i, _| {
            if i / ARM_DOF == arm {
                self.scales[i]
            } else {
                0.0
            }
        })
    }

    /// k_cms clamped into the bounds.
    pub fn clamp(&self, k: f64) -> f64 {
        k.clamp(self.k_min, self.k_max)
    }
}

/// The least-squares common mode stiffnesses for a given K_J shape: the k_cms whose K_J is closest,
/// joint by joint in the log sense, to `k_joint` (used to start CMS from a scenario's K_J).
pub fn fit_common_mode(profile: &CmsProfile, k_joint: &CellVector) -> [f64; 2] {
    std::array::from_fn(|arm| {
        let mut log_sum = 0.0;
        for i in 0..ARM_DOF {
            let j = arm * ARM_DOF + i;
            log_sum += (k_joint[j] / profile.scales[j]).ln();
        }
        profile.clamp((log_sum / ARM_DOF as f64).exp())
    })
}

const _: () = assert!(CELL_DOF == 2 * ARM_DOF);
