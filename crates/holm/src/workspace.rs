//! Kinematic limits of the hands (eq. 14): the world position of every hand at every knot lies
//! in a box, in polar coordinates about the object's CoM (Sec. VI-4).

use std::sync::Arc;

use dcm_model::rotate;
use dcm_nlp::compose::LocalFunction;
use nalgebra::{SVector, Vector2};
use num_dual::DualNum;

use crate::chart::ContactChart;

/// World position of a hand on the surface; arguments `[x, z, phi, sigma]` (`sigma` the
/// contact coordinate of [`ContactChart`]).
#[derive(Debug, Clone)]
pub struct SurfaceHandPosition {
    /// The object's outline and contact coordinate.
    pub chart: Arc<ContactChart>,
}

impl LocalFunction<4, 2> for SurfaceHandPosition {
    fn eval<D: DualNum<Primitive = f64> + Copy>(&self, z: &SVector<D, 4>) -> SVector<D, 2> {
        let p = rotate(z[2], self.chart.point(z[3]));
        SVector::from([z[0] + p.x, z[1] + p.y])
    }
}

/// World position of a swinging hand; arguments `[x, z, phi, beta, r]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingHandPosition;

impl LocalFunction<5, 2> for SwingHandPosition {
    fn eval<D: DualNum<Primitive = f64> + Copy>(&self, z: &SVector<D, 5>) -> SVector<D, 2> {
        let (s, c) = z[3].sin_cos();
        let p = rotate(z[2], Vector2::new(z[4] * c, z[4] * s));
        SVector::from([z[0] + p.x, z[1] + p.y])
    }
}
