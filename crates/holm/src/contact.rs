//! Contact-phase families: the hand's wrench on the object from the vertex friction cone
//! (eqs. 16, 25) at a polar contact on the outline (eqs. 17, 18, Fig. 9).
//!
//! In contact the location is one variable per contact span, its contact coordinate `sigma`
//! (polar angle `beta = B(sigma)`, see [`crate::chart`]; no slip, eq. 17, and `r = rho(beta)`,
//! on the surface, eq. 18, both implicit), and the force is `a1 v1 + a2 v2` (the coefficients
//! in units of [`FORCE_UNIT`]) with `a >= 0` as variable bounds, so every iterate's force is
//! permissible.

use std::sync::Arc;

use dcm_model::{FrictionCone, rotate};
use dcm_nlp::compose::LocalFunction;
use nalgebra::SVector;
use num_dual::DualNum;

use crate::chart::ContactChart;

/// The unit (N) of the cone coefficient variables `a1, a2`: the force is
/// `FORCE_UNIT (a1 v1 + a2 v2)`. A variable scaling, so the physics and the cost are those of
/// the forces in newtons (bounds and the force-regularization weight are converted).
///
/// Why: IPOPT is not scale invariant (bound push, barrier, Hessian regularization), and with
/// the coefficients in newtons the bimanual feasibility phases crawled with every hand's
/// coefficients pinned near zero. Measured on the Table I benchmark (median iterations,
/// 15/15 successes each, Cnt2Cnt / Cnt2Sw / Sw2Cnt / Cnt&Cnt / Cnt&Sw2Cnt / Cnt&Cnt2Sw, with
/// the contact coordinate of `crate::chart`): 1 N 32 / 36 / 28 / 42 / 26 / 41, 3 N 33 / 35 /
/// 30 / 34 / 24 / 41, 5 N 36 / 33 / 32 / 31 / 25 / 45, 10 N 42 / 36 / 40 / 31 / 23 / 48,
/// 0.1 N 37 / 33 / 36 / 83 / 41 / 43; on the held-out runs 15-29, 1 N 33 / 35 / 27 / 58 / 27
/// / 45 and 3 N 31 / 31 / 29 / 35 / 29 / 38. 3 N trades one or two iterations on the
/// making-contact kinds for the largest gain on Cnt&Cnt.
pub const FORCE_UNIT: f64 = 3.0;

/// `w - W(phi, beta, a1, a2) = 0`: the hand's wrench `w = (fx, fz, tau)` on the object in the
/// plane. Arguments `[phi, sigma, a1, a2, wx, wz, wtau]`, `sigma` the
/// contact coordinate of [`ContactChart`] (polar angle `beta = B(sigma)`).
///
/// The moment `(R p) x (R f) = p x f` does not depend on `phi`, so only the force rotates.
#[derive(Debug, Clone)]
pub struct ConeWrench {
    /// The object's outline and contact coordinate.
    pub chart: Arc<ContactChart>,
    /// Friction coefficient `mu`.
    pub mu: f64,
}

impl LocalFunction<7, 3> for ConeWrench {
    fn eval<D: DualNum<Primitive = f64> + Copy>(&self, z: &SVector<D, 7>) -> SVector<D, 3> {
        let surface = self.chart.surface(z[1]);
        let local = FrictionCone::at(&surface, self.mu).force(z[2] * FORCE_UNIT, z[3] * FORCE_UNIT);
        let world = rotate(z[0], local);
        let moment = surface.point.x * local.y - surface.point.y * local.x;
        SVector::from([z[4] - world.x, z[5] - world.y, z[6] - moment])
    }
}
