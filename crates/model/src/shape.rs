//! Shape descriptions and their construction into polar outlines about the section's centroid.
//!
//! Sharp polygon corners have no continuous normal, and an interpolating cubic rings near a kink,
//! so boxes and parallelograms are rounded: each corner becomes a circular arc of radius
//! [`ROUNDING_FRACTION`] times the smaller distance between opposite sides (9 mm for the paper's
//! 0.63 m x 0.36 m box), sampled at [`POLYGON_KNOTS`] uniform polar angles (0.5 degree apart).
//! With these numbers the spline's normals on the faces match the face normals within 1e-3 once
//! a few knots away from a corner arc (see the tests for the measured band).

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::ModelError;
use crate::outline::Outline;
use crate::spline::{MIN_KNOTS, fit_nonuniform};

/// Corner rounding radius as a fraction of the smaller distance between opposite sides.
pub const ROUNDING_FRACTION: f64 = 0.025;
/// Uniform polar knots for rounded polygons and point-list splines.
pub const POLYGON_KNOTS: usize = 720;
/// Uniform polar knots for circles (the radius is constant, so any count is exact).
pub const CIRCLE_KNOTS: usize = 64;

/// The object's cross-section in the task plane.
///
/// Sizes in metres; `skew` in radians (a scenario's `skew_deg` converts before it gets here).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Shape {
    /// A rectangle `width` along the plane's x by `height` along z, corners slightly rounded.
    Box { width: f64, height: f64 },
    /// A cylinder lying along the robot-human axis: a circle of `radius`.
    Cylinder { radius: f64 },
    /// A parallelogram with horizontal sides of `width`, vertical extent `height`, and its side
    /// edges leaning by `skew` from the vertical (the top side shifted by `height tan(skew)`
    /// toward +x). Corners slightly rounded.
    Parallelogram { width: f64, height: f64, skew: f64 },
    /// A sphere; its planar section through the CoM is a circle of `radius`.
    Sphere { radius: f64 },
    /// A closed counter-clockwise point list `[x, z]` through which the outline passes, in any
    /// coordinates: the polar origin becomes the centroid of the spline region, and the
    /// polar angles of the points about it must increase strictly (star-shaped).
    Spline { points: Vec<[f64; 2]> },
}

impl Shape {
    /// Builds the polar outline of the section about its centroid.
    pub fn outline(&self) -> Result<Outline, ModelError> {
        match self {
            Shape::Box { width, height } => parallelogram_outline(*width, *height, 0.0),
            Shape::Parallelogram {
                width,
                height,
                skew,
            } => parallelogram_outline(*width, *height, *skew),
            Shape::Cylinder { radius } | Shape::Sphere { radius } => circle_outline(*radius),
            Shape::Spline { points } => spline_outline(points),
        }
    }
}

fn positive(what: &'static str, value: f64) -> Result<f64, ModelError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(ModelError::NonPositive { what, value })
    }
}

/// A circle of `radius` about its centre.
pub fn circle_outline(radius: f64) -> Result<Outline, ModelError> {
    positive("radius", radius)?;
    Outline::from_polar_samples(&[radius; CIRCLE_KNOTS], [0.0, 0.0])
}

/// A parallelogram centred on its centroid (see [`Shape::Parallelogram`]), corners rounded.
pub fn parallelogram_outline(width: f64, height: f64, skew: f64) -> Result<Outline, ModelError> {
    positive("width", width)?;
    positive("height", height)?;
    if !(skew.is_finite() && skew.abs() < FRAC_PI_2) {
        return Err(ModelError::OutOfRange {
            what: "skew",
            range: "(-pi/2, pi/2) rad",
            value: skew,
        });
    }
    let shift = height * skew.tan();
    let (hw, hh, hs) = (0.5 * width, 0.5 * height, 0.5 * shift);
    let corners = [
        Vector2::new(-hw - hs, -hh),
        Vector2::new(hw - hs, -hh),
        Vector2::new(hw + hs, hh),
        Vector2::new(-hw + hs, hh),
    ];
    let rounding = ROUNDING_FRACTION * height.min(width * skew.cos());
    let polygon = RoundedPolygon::new(&corners, rounding);
    let rho: Vec<f64> = (0..POLYGON_KNOTS)
        .map(|k| polygon.radius(TAU * k as f64 / POLYGON_KNOTS as f64))
        .collect();
    Outline::from_polar_samples(&rho, [0.0, 0.0])
}

/// A convex polygon whose corners are replaced by arcs of one radius: the set of points within
/// `rounding` of the polygon shrunk inward by `rounding`.
struct RoundedPolygon {
    inner: Vec<Vector2<f64>>,
    rounding: f64,
}

impl RoundedPolygon {
    /// `corners`: a convex counter-clockwise polygon containing the origin.
    fn new(corners: &[Vector2<f64>], rounding: f64) -> Self {
        let n = corners.len();
        let outward = |i: usize| {
            let e = corners[(i + 1) % n] - corners[i];
            Vector2::new(e.y, -e.x).normalize()
        };
        // Inner corner i lies where the sides before and after corner i, moved inward by
        // `rounding`, intersect: n_a . x = n_a . c_i - rounding, n_b . x = n_b . c_i - rounding.
        let inner = (0..n)
            .map(|i| {
                let na = outward((i + n - 1) % n);
                let nb = outward(i);
                let ra = na.dot(&corners[i]) - rounding;
                let rb = nb.dot(&corners[i]) - rounding;
                let det = na.x * nb.y - na.y * nb.x;
                Vector2::new((ra * nb.y - rb * na.y) / det, (na.x * rb - nb.x * ra) / det)
            })
            .collect();
        Self { inner, rounding }
    }

    /// Distance from `p` to the inner polygon (zero inside): the definition the closed form of
    /// [`Self::radius`] is tested against.
    #[cfg(test)]
    fn distance_to_inner(&self, p: Vector2<f64>) -> f64 {
        let n = self.inner.len();
        let mut inside = true;
        let mut best = f64::INFINITY;
        for i in 0..n {
            let a = self.inner[i];
            let b = self.inner[(i + 1) % n];
            let e = b - a;
            let rel = p - a;
            if e.x * rel.y - e.y * rel.x < 0.0 {
                inside = false;
            }
            let s = (rel.dot(&e) / e.norm_squared()).clamp(0.0, 1.0);
            best = best.min((rel - e * s).norm());
        }
        if inside { 0.0 } else { best }
    }

    /// Boundary radius along polar angle `beta`. The rounded polygon is the union of the inner
    /// polygon, one rectangle of depth `rounding` on the outside of each inner side and one disc
    /// of radius `rounding` about each inner corner; it is convex and contains the origin, so the
    /// ray leaves it where the farthest of these pieces ends: the outer side of a rectangle the
    /// ray crosses within its length, or the far intersection with a corner's disc.
    fn radius(&self, beta: f64) -> f64 {
        let dir = Vector2::new(beta.cos(), beta.sin());
        let n = self.inner.len();
        let mut exit = 0.0_f64;
        for i in 0..n {
            let a = self.inner[i];
            let e = self.inner[(i + 1) % n] - a;
            let outward = Vector2::new(e.y, -e.x) / e.norm();
            let approach = outward.dot(&dir);
            if approach > 0.0 {
                let t = (outward.dot(&a) + self.rounding) / approach;
                let along = (dir * t - a).dot(&e) / e.norm_squared();
                if (0.0..=1.0).contains(&along) {
                    exit = exit.max(t);
                }
            }
            let reach = dir.dot(&a);
            let discriminant = reach * reach - a.norm_squared() + self.rounding * self.rounding;
            if discriminant >= 0.0 {
                exit = exit.max(reach + discriminant.sqrt());
            }
        }
        exit
    }
}

/// Steps allowed to move the polar origin onto the centroid of the spline region.
const CENTRING_ITERATIONS: usize = 100;
/// Centring stops when the centroid offset is below this fraction of the outline's size.
const CENTRING_TOLERANCE: f64 = 1e-13;

/// The closed spline through a counter-clockwise point list, centred on its own centroid.
///
/// The spline interpolates the points in polar form, so the curve depends on the polar origin.
/// Starting at the polygon's centroid, the origin is moved to the centroid of the spline region
/// and the spline rebuilt until the two agree.
pub fn spline_outline(points: &[[f64; 2]]) -> Result<Outline, ModelError> {
    if points.len() < MIN_KNOTS {
        return Err(ModelError::TooFewPoints {
            needed: MIN_KNOTS,
            got: points.len(),
        });
    }
    if let Some(bad) = points.iter().flatten().find(|v| !v.is_finite()) {
        return Err(ModelError::NonFinite {
            what: "outline point coordinate",
            value: *bad,
        });
    }
    let pts: Vec<Vector2<f64>> = points.iter().map(|p| Vector2::new(p[0], p[1])).collect();
    let (area, mut origin) = polygon_area_centroid(&pts);
    let size = pts.iter().map(|p| (p - origin).norm()).fold(0.0, f64::max);
    if area <= 1e-12 * size * size {
        return Err(ModelError::NotCounterClockwise { area });
    }
    let mut offset = f64::INFINITY;
    for _ in 0..CENTRING_ITERATIONS {
        let outline = spline_about(&pts, origin)?;
        let shift = outline.centroid();
        offset = shift.norm();
        if offset <= CENTRING_TOLERANCE * size {
            return Ok(outline);
        }
        origin += shift;
    }
    Err(ModelError::CentroidNotConverged {
        offset,
        iterations: CENTRING_ITERATIONS,
    })
}

/// Signed area (positive counter-clockwise) and centroid of a simple polygon (shoelace).
fn polygon_area_centroid(pts: &[Vector2<f64>]) -> (f64, Vector2<f64>) {
    let n = pts.len();
    let mut twice_area = 0.0;
    let mut moment = Vector2::zeros();
    for i in 0..n {
        let a = pts[i];
        let b = pts[(i + 1) % n];
        let cross = a.x * b.y - a.y * b.x;
        twice_area += cross;
        moment += (a + b) * cross;
    }
    let area = 0.5 * twice_area;
    (area, moment / (6.0 * area))
}

/// The uniform-knot outline through `pts` in polar form about `origin`.
fn spline_about(pts: &[Vector2<f64>], origin: Vector2<f64>) -> Result<Outline, ModelError> {
    let n = pts.len();
    let rel: Vec<Vector2<f64>> = pts.iter().map(|p| p - origin).collect();
    if let Some(index) = rel.iter().position(|p| p.norm() <= 0.0) {
        return Err(ModelError::NotStarShaped { index });
    }
    let mut knots = Vec::with_capacity(n);
    let mut beta = rel[0].y.atan2(rel[0].x);
    knots.push(beta);
    for i in 1..=n {
        let a = rel[i - 1];
        let b = rel[i % n];
        let step = (a.x * b.y - a.y * b.x).atan2(a.dot(&b));
        if step <= 0.0 {
            return Err(ModelError::NotStarShaped { index: i % n });
        }
        beta += step;
        if i < n {
            knots.push(beta);
        }
    }
    // Strictly increasing steps that close the loop must turn exactly once around the origin.
    let turned = beta - knots[0];
    if (turned - TAU).abs() > PI {
        return Err(ModelError::NotStarShaped { index: 0 });
    }
    let radii: Vec<f64> = rel.iter().map(|p| p.norm()).collect();
    let fitted = fit_nonuniform(TAU, &knots, &radii)?;
    let rho: Vec<f64> = (0..POLYGON_KNOTS)
        .map(|k| fitted.value(TAU * k as f64 / POLYGON_KNOTS as f64))
        .collect();
    Outline::from_polar_samples(&rho, [origin.x, origin.y])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rounded_polygon_radius_lies_at_the_rounding_distance_from_the_inner_polygon() {
        let (hw, hh, hs) = (0.2, 0.15, 0.3 * 0.3f64.tan() * 0.5);
        let parallelogram = [
            Vector2::new(-hw - hs, -hh),
            Vector2::new(hw - hs, -hh),
            Vector2::new(hw + hs, hh),
            Vector2::new(-hw + hs, hh),
        ];
        let square = [
            Vector2::new(-0.3, -0.2),
            Vector2::new(0.3, -0.2),
            Vector2::new(0.3, 0.2),
            Vector2::new(-0.3, 0.2),
        ];
        for (corners, rounding) in [(&parallelogram, 0.02), (&square, 0.05)] {
            let polygon = RoundedPolygon::new(corners, rounding);
            for k in 0..997 {
                let beta = TAU * k as f64 / 997.0;
                let dir = Vector2::new(beta.cos(), beta.sin());
                let r = polygon.radius(beta);
                // On the boundary, and the distance grows through it (the ray leaves there).
                let on = polygon.distance_to_inner(dir * r);
                assert!((on - rounding).abs() < 1e-12, "beta {beta}: distance {on}");
                assert!(polygon.distance_to_inner(dir * (r - 1e-6)) < rounding);
                assert!(polygon.distance_to_inner(dir * (r + 1e-6)) > rounding);
            }
        }
    }
}
