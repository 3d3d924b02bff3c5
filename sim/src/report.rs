//! The JSON form of the matrices and poses cdsim writes: arrays of rows.

use nalgebra::{Dim, Isometry3, Matrix, RawStorage};

/// A matrix as an array of rows.
pub fn rows<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(m: &Matrix<f64, R, C, S>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

/// A pose as a 4×4 homogeneous matrix, rows.
pub fn homogeneous(t: &Isometry3<f64>) -> Vec<Vec<f64>> {
    rows(&t.to_homogeneous())
}
