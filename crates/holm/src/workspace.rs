//! Kinematic limits of the hands (eq. 14): the world position of every hand at every knot lies
//! in a box, in polar coordinates about the object's CoM (Sec. VI-4).

use std::sync::Arc;

use dcm_model::rotate;
use dcm_nlp::compose::LocalFunction;
use nalgebra::{SMatrix, SVector, UnitComplex, Vector2};
use num_dual::{Dual2_64, DualNum};

use crate::chart::ContactChart;
use crate::contact::rotation_rate;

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

    /// By hand, like [`crate::contact::ConeWrench`]: only the outline point needs
    /// differentiating, in `sigma` alone.
    fn hand_jacobian(&self, z: &SVector<f64, 4>) -> Option<(SVector<f64, 2>, SMatrix<f64, 2, 4>)> {
        let (rotation, [p, dp, _]) = self.parts(z);
        let (world, turning, sliding) = (rotation * p, rotation_rate(&rotation, p), rotation * dp);
        let value = SVector::from([z[0] + world.x, z[1] + world.y]);
        let jacobian = SMatrix::<f64, 2, 4>::new(
            1.0, 0.0, turning.x, sliding.x, //
            0.0, 1.0, turning.y, sliding.y,
        );
        Some((value, jacobian))
    }

    /// `lambda . R(phi) p(sigma)` plus linear terms, with `R'' = -R`.
    fn hand_weighted_hessian(
        &self,
        z: &SVector<f64, 4>,
        weights: &SVector<f64, 2>,
    ) -> Option<SMatrix<f64, 4, 4>> {
        let (rotation, [p, dp, ddp]) = self.parts(z);
        let along = |v: Vector2<f64>| weights[0] * v.x + weights[1] * v.y;
        let mut hessian = SMatrix::<f64, 4, 4>::zeros();
        hessian[(2, 2)] = -along(rotation * p);
        hessian[(2, 3)] = along(rotation_rate(&rotation, dp));
        hessian[(3, 2)] = hessian[(2, 3)];
        hessian[(3, 3)] = along(rotation * ddp);
        Some(hessian)
    }
}

impl SurfaceHandPosition {
    /// `R(phi)` and the outline point with its first and second derivatives in `sigma`.
    fn parts(&self, z: &SVector<f64, 4>) -> (UnitComplex<f64>, [Vector2<f64>; 3]) {
        let p = self.chart.point(Dual2_64::new(z[3], 1.0, 0.0));
        let derivatives = [p.map(|c| c.re), p.map(|c| c.v1), p.map(|c| c.v2)];
        (UnitComplex::new(z[2]), derivatives)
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

#[cfg(test)]
mod tests {
    use super::*;
    use dcm_model::Shape;
    use dcm_nlp::compose::hand_derivative_error;

    #[test]
    fn hand_derivatives_of_the_surface_hand_position_match_its_duals() {
        let outline = Shape::Parallelogram {
            width: 0.5,
            height: 0.3,
            skew: 0.4,
        }
        .outline()
        .unwrap();
        let family = SurfaceHandPosition {
            chart: Arc::new(ContactChart::new(&outline).unwrap()),
        };
        // Two turns of sigma, so every corner of the outline is crossed.
        for i in 0..400 {
            let t = i as f64;
            let z = SVector::from([
                (1.3 * t).sin(),
                (0.7 * t).cos(),
                3.0 * (0.9 * t).sin(),
                -7.0 + 14.0 * t / 400.0,
            ]);
            let weights = SVector::from([2.0 * (1.1 * t).cos(), 3.0 * (0.3 * t).sin()]);
            let error = hand_derivative_error(&family, &z, &weights).expect("written by hand");
            assert!(error < 1e-10, "at {z:?}: {error:e}");
        }
    }
}
