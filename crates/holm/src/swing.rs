//! Swing-phase families: polar kinematics away from the surface (eqs. 19, 20) and the two
//! transitions to and from the contact location (lift-off after Cnt, landing on the
//! pre-contact knot, eq. 22). Zero force in swing (eqs. 21, 23) is implicit: those knots'
//! wrench variables are fixed at zero.

use std::sync::Arc;

use dcm_model::Outline;
use dcm_nlp::compose::LocalFunction;
use nalgebra::SVector;
use num_dual::DualNum;

use crate::chart::ContactChart;

/// Radial clearance `r - rho(beta)` (the polar stand-in for the signed distance `d` of
/// eq. 20); arguments `[beta, r]`, bounded below by a small positive margin.
#[derive(Debug, Clone)]
pub struct Clearance {
    /// The object's outline.
    pub outline: Arc<Outline>,
}

impl LocalFunction<2, 1> for Clearance {
    fn eval<D: DualNum<Primitive = f64> + Copy>(&self, z: &SVector<D, 2>) -> SVector<D, 1> {
        SVector::from([self.outline.radial_clearance(z[0], z[1])])
    }
}

/// The trapezoidal step between the contact location `(beta_c, rho(beta_c))`, where the hand
/// is at rest relative to the object (eq. 17), and a swing knot `(beta, r, betad, rd)`.
/// Arguments `[sigma_c, beta, r, betad, rd, T_p]`, `beta_c = B(sigma_c)` (see [`ContactChart`]).
///
/// Lift-off (contact knot first): `beta - beta_c - h/2 betad`, `r - rho(beta_c) - h/2 rd`.
/// Landing (swing knot first, onto the pre-contact knot): `beta_c - beta - h/2 betad`,
/// `rho(beta_c) - r - h/2 rd`.
#[derive(Debug, Clone)]
pub struct ContactTransition {
    /// The object's outline and contact coordinate.
    pub chart: Arc<ContactChart>,
    /// Intervals per phase `n`.
    pub intervals: usize,
    /// True for landing, false for lift-off.
    pub landing: bool,
}

impl LocalFunction<6, 2> for ContactTransition {
    fn eval<D: DualNum<Primitive = f64> + Copy>(&self, z: &SVector<D, 6>) -> SVector<D, 2> {
        let half_step = z[5] * (0.5 / self.intervals as f64);
        let beta_c = self.chart.beta(z[0]);
        let surface_r = self.chart.outline().rho(beta_c);
        let (d_beta, d_r) = if self.landing {
            (beta_c - z[1], surface_r - z[2])
        } else {
            (z[1] - beta_c, z[2] - surface_r)
        };
        SVector::from([d_beta - half_step * z[3], d_r - half_step * z[4]])
    }
}
