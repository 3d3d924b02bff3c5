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

/// Reading back numbers that may be NaN: JSON has no NaN, serde_json writes it as `null`, and
/// these read `null` as NaN again (a controller without common mode stiffnesses reports NaN).
pub mod nan_as_null {
    use serde::{Deserialize, Deserializer};

    /// One number.
    pub fn number<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }

    /// A pair.
    pub fn pair<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 2], D::Error> {
        Ok(<[Option<f64>; 2]>::deserialize(d)?.map(|v| v.unwrap_or(f64::NAN)))
    }

    /// A pair that may be absent: `null`, or a pair with a `null` in it (the earlier form of
    /// "no such pair"), reads as `None`.
    pub fn optional_pair<'de, D: Deserializer<'de>>(d: D) -> Result<Option<[f64; 2]>, D::Error> {
        Ok(Option::<[Option<f64>; 2]>::deserialize(d)?.and_then(|[a, b]| Some([a?, b?])))
    }

    /// A list.
    pub fn list<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        Ok(Vec::<Option<f64>>::deserialize(d)?
            .into_iter()
            .map(|v| v.unwrap_or(f64::NAN))
            .collect())
    }
}
