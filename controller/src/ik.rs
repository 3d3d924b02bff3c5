//! Inverse kinematics of one arm by damped least squares, with a null-space pull towards a
//! preferred posture. Used to place the cell (initial postures) and to reject unreachable poses.

use nalgebra::{Isometry3, SMatrix};

use crate::{ARM_DOF, ArmVector, Error, Result, SerialChain, Vector6, kinematics};

/// Settings of [`solve`].
#[derive(Clone, Copy, Debug)]
pub struct IkOptions {
    /// Damping λ of B⁺ = Bᵀ(BBᵀ + λI)⁻¹.
    pub damping: f64,
    /// Accepted position residual (m).
    pub tol_m: f64,
    /// Accepted orientation residual (rad).
    pub tol_rad: f64,
    /// Iteration cap.
    pub max_iterations: usize,
    /// Gain of the null-space pull towards the preferred posture.
    pub posture_gain: f64,
}

impl Default for IkOptions {
    fn default() -> Self {
        Self {
            damping: 1e-6,
            tol_m: 1e-9,
            tol_rad: 1e-9,
            max_iterations: 2000,
            posture_gain: 0.1,
        }
    }
}

/// Pose error `[p_target − p; log(R_target Rᵀ)]`, base frame.
pub fn pose_error(target: &Isometry3<f64>, current: &Isometry3<f64>) -> Vector6 {
    let dp = target.translation.vector - current.translation.vector;
    let dr = (target.rotation * current.rotation.inverse()).scaled_axis();
    Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}

/// Joint angles that put the tip at `t_base_tip`, starting from `q0`, staying inside the position
/// limits, and drifting in the null space towards `preferred`.
pub fn solve(
    chain: &SerialChain,
    t_base_tip: &Isometry3<f64>,
    q0: &ArmVector,
    preferred: &ArmVector,
    opts: &IkOptions,
    what: &str,
) -> Result<ArmVector> {
    let (lower, upper) = chain.position_limits();
    let mut q = *q0;
    let mut err = Vector6::zeros();
    for _ in 0..opts.max_iterations {
        let state = chain.forward(&q);
        err = pose_error(t_base_tip, &state.t_base_tip);
        let (em, er) = (err.fixed_rows::<3>(0).norm(), err.fixed_rows::<3>(3).norm());
        if em < opts.tol_m && er < opts.tol_rad {
            return Ok(q);
        }
        let j = kinematics::point_jacobian(&state, &state.t_base_tip.translation.vector);
        let jjt = j * j.transpose() + SMatrix::<f64, 6, 6>::identity() * opts.damping;
        let Some(inv) = jjt.try_inverse() else { break };
        let pinv = j.transpose() * inv;
        let null = SMatrix::<f64, ARM_DOF, ARM_DOF>::identity() - pinv * j;
        // The posture pull leaks through the damped projector; drop it for the final digits.
        let posture = if em > 1e-3 || er > 1e-3 {
            opts.posture_gain
        } else {
            0.0
        };
        let mut dq = pinv * err + null * ((preferred - q) * posture);
        let step = dq.amax();
        if step > 0.2 {
            dq *= 0.2 / step;
        }
        q += dq;
        for i in 0..ARM_DOF {
            q[i] = q[i].clamp(lower[i], upper[i]);
        }
    }
    Err(Error::Unreachable {
        what: what.to_owned(),
        residual_m: err.fixed_rows::<3>(0).norm(),
        residual_rad: err.fixed_rows::<3>(3).norm(),
        iterations: opts.max_iterations,
    })
}

/// The smallest distance of `q` to its position limits (rad; +∞ for a chain of continuous
/// joints).
pub fn limit_margin(chain: &SerialChain, q: &ArmVector) -> f64 {
    let (lo, hi) = chain.position_limits();
    (0..ARM_DOF)
        .map(|i| (q[i] - lo[i]).min(hi[i] - q[i]))
        .fold(f64::INFINITY, f64::min)
}

/// Every distinct solution of `t_base_tip` that `starts` deterministic starts (spread over 80 %
/// of each joint's range, ±π for a continuous joint; `seed` picks them) reach, largest
/// joint-limit margin first; the error, when none does, is the nearest start's residual.
pub fn solve_all(
    chain: &SerialChain,
    t_base_tip: &Isometry3<f64>,
    starts: usize,
    seed: u64,
    what: &str,
) -> Result<Vec<(ArmVector, f64)>> {
    let (lo, hi) = chain.position_limits();
    let mut state = seed ^ 0x9e37_79b9_7f4a_7c15;
    let mut uniform = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut found: Vec<(ArmVector, f64)> = Vec::new();
    let mut nearest: Option<Error> = None;
    for _ in 0..starts {
        let q0 = ArmVector::from_fn(|i, _| {
            let (l, h) = if lo[i].is_finite() && hi[i].is_finite() {
                (lo[i], hi[i])
            } else {
                (-std::f64::consts::PI, std::f64::consts::PI)
            };
            let mid = 0.5 * (l + h);
            mid + 0.8 * (h - l) * (uniform() - 0.5)
        });
        match solve(chain, t_base_tip, &q0, &q0, &IkOptions::default(), what) {
            Ok(q) => {
                if !found.iter().any(|(f, _)| (f - q).amax() < 1e-4) {
                    found.push((q, limit_margin(chain, &q)));
                }
            }
            Err(e) => {
                let worse = match (&nearest, &e) {
                    (
                        Some(Error::Unreachable { residual_m: a, .. }),
                        Error::Unreachable { residual_m: b, .. },
                    ) => b < a,
                    (None, _) => true,
                    _ => false,
                };
                if worse {
                    nearest = Some(e);
                }
            }
        }
    }
    if found.is_empty() {
        return Err(nearest.unwrap_or(Error::Unreachable {
            what: what.to_owned(),
            residual_m: f64::INFINITY,
            residual_rad: f64::INFINITY,
            iterations: 0,
        }));
    }
    found.sort_by(|a, b| b.1.total_cmp(&a.1));
    Ok(found)
}
