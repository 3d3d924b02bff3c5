//! Input checks shared by the controller and the scenario loader: finite, positive, symmetric, SPD.

use crate::{Error, Matrix6, Result};

/// Rejects NaN and ±inf, naming `field` and the offending index.
pub fn finite(field: &str, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(Error::NonFinite {
            field: field.to_owned(),
            index,
            value: values[index],
        }),
        None => Ok(()),
    }
}

/// Rejects values ≤ 0 (and non-finite ones).
pub fn positive(field: &str, values: &[f64]) -> Result<()> {
    finite(field, values)?;
    match values.iter().position(|v| *v <= 0.0) {
        Some(index) => Err(Error::NonPositive {
            field: field.to_owned(),
            index,
            value: values[index],
        }),
        None => Ok(()),
    }
}

/// Exact length check for user-given vectors.
pub fn length<T>(field: &str, values: &[T], expected: usize) -> Result<()> {
    if values.len() == expected {
        Ok(())
    } else {
        Err(Error::WrongLength {
            field: field.to_owned(),
            expected,
            found: values.len(),
        })
    }
}

/// A stiffness must be finite, symmetric (to 1e-9 relative) and positive definite.
pub fn stiffness_matrix(field: &str, k: &Matrix6) -> Result<()> {
    finite(field, k.as_slice())?;
    let scale = k.amax().max(f64::MIN_POSITIVE);
    let asymmetry = (k - k.transpose()).amax();
    if asymmetry > 1e-9 * scale {
        return Err(Error::NotSymmetric {
            field: field.to_owned(),
            asymmetry,
        });
    }
    let min_eigenvalue = k.symmetric_eigenvalues().min();
    if min_eigenvalue <= 0.0 {
        return Err(Error::NotPositiveDefinite {
            field: field.to_owned(),
            min_eigenvalue,
        });
    }
    Ok(())
}
