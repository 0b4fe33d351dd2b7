//! From the file schema to the validated [`Scenario`]: every impossible value is rejected with the
//! dotted key and the reason, values are checked in file units (so the message quotes what the
//! user wrote), and degrees become radians only after a value passed.

use crate::ScenarioError;
use crate::outline;
use crate::raw::{
    RawChange, RawHuman, RawObject, RawPartner, RawPlanner, RawScenario, RawSim, RawSuccess,
    ShapeKind,
};
use crate::types::{
    AxisGains, HumanSpec, IntentChange, ObjectSpec, PartnerSpec, PlanarPose, PlannerParams,
    Scenario, SensorNoise, Shape, SimParams, SuccessCriteria,
};

type Result<T> = std::result::Result<T, ScenarioError>;

/// Relative tolerance for "a whole number of" checks, far below any meaningful mismatch but above
/// the rounding of decimal inputs such as 0.001 s.
const WHOLE_NUMBER_RTOL: f64 = 1e-9;

const LCM_SCHEMES: [&str; 3] = ["udpm://", "memq://", "file://"];

/// Validates `raw`, read from `origin`; `default_name` is used when the file gives no name.
pub(crate) fn scenario(raw: RawScenario, origin: &str, default_name: &str) -> Result<Scenario> {
    let check = Checker { origin };
    let name = match raw.name {
        Some(name) if name.trim().is_empty() => {
            return Err(check.invalid("name", "must not be empty"));
        }
        Some(name) => name,
        None => default_name.to_owned(),
    };
    let object = check.object(&raw.object)?;
    let start = check.pose("start.pose", raw.start.pose)?;
    let goal = check.pose("goal.pose", raw.goal.pose)?;
    let planner = check.planner(&raw.planner)?;
    let sim = check.sim(raw.sim)?;
    let partner = check.partner(&raw.partner, sim.time_limit_s)?;
    let human = raw
        .human
        .as_ref()
        .map(|h| check.human(h, &partner))
        .transpose()?;
    let success = check.success(&raw.success)?;
    Ok(Scenario {
        name,
        description: raw.description,
        object,
        start,
        goal,
        partner,
        human,
        planner,
        sim,
        success,
    })
}

struct Checker<'a> {
    origin: &'a str,
}

impl Checker<'_> {
    fn invalid(&self, key: &str, reason: impl Into<String>) -> ScenarioError {
        ScenarioError::Invalid {
            origin: self.origin.to_owned(),
            key: key.to_owned(),
            reason: reason.into(),
        }
    }

    fn finite(&self, key: &str, value: f64) -> Result<f64> {
        if value.is_finite() {
            Ok(value)
        } else {
            Err(self.invalid(key, format!("must be a finite number, got {value}")))
        }
    }

    fn positive(&self, key: &str, value: f64) -> Result<f64> {
        if self.finite(key, value)? > 0.0 {
            Ok(value)
        } else {
            Err(self.invalid(key, format!("must be positive, got {value}")))
        }
    }

    fn non_negative(&self, key: &str, value: f64) -> Result<f64> {
        if self.finite(key, value)? >= 0.0 {
            Ok(value)
        } else {
            Err(self.invalid(key, format!("must not be negative, got {value}")))
        }
    }

    fn at_least_two(&self, key: &str, value: i64) -> Result<usize> {
        usize::try_from(value)
            .ok()
            .filter(|&v| v >= 2)
            .ok_or_else(|| self.invalid(key, format!("must be at least 2, got {value}")))
    }

    /// `[x m, z m, phi deg]` -> pose with phi in radians.
    fn pose(&self, key: &str, [x, z, phi_deg]: [f64; 3]) -> Result<PlanarPose> {
        Ok(PlanarPose {
            x: self.finite(&format!("{key}[0]"), x)?,
            z: self.finite(&format!("{key}[1]"), z)?,
            phi: self.finite(&format!("{key}[2]"), phi_deg)?.to_radians(),
        })
    }

    /// Partner gains: zero is allowed (a passive axis, Fig. 16), negative is not.
    fn gains(&self, key: &str, [x, z, phi]: [f64; 3]) -> Result<AxisGains> {
        Ok(AxisGains {
            x: self.non_negative(&format!("{key}[0]"), x)?,
            z: self.non_negative(&format!("{key}[1]"), z)?,
            phi: self.non_negative(&format!("{key}[2]"), phi)?,
        })
    }

    fn object(&self, raw: &RawObject) -> Result<ObjectSpec> {
        let shape = self.shape(raw)?;
        Ok(ObjectSpec {
            shape,
            length: self.positive("object.length", raw.length)?,
            mass: self.positive("object.mass", raw.mass)?,
            friction: self.positive("object.friction", raw.friction)?,
        })
    }

    fn shape(&self, raw: &RawObject) -> Result<Shape> {
        let (name, needed): (&str, &[&str]) = match raw.shape {
            ShapeKind::Box => ("box", &["width", "height"]),
            ShapeKind::Cylinder => ("cylinder", &["radius"]),
            ShapeKind::Parallelogram => ("parallelogram", &["width", "height", "skew_deg"]),
            ShapeKind::Sphere => ("sphere", &["radius"]),
            ShapeKind::Spline => ("spline", &["points"]),
        };
        let present = [
            ("width", raw.width.is_some()),
            ("height", raw.height.is_some()),
            ("skew_deg", raw.skew_deg.is_some()),
            ("radius", raw.radius.is_some()),
            ("points", raw.points.is_some()),
        ];
        for (key, is_present) in present {
            let is_needed = needed.contains(&key);
            if is_present && !is_needed {
                return Err(self.invalid(
                    &format!("object.{key}"),
                    format!(
                        "not a key of shape \"{name}\" (it takes {})",
                        needed.join(", ")
                    ),
                ));
            }
            if is_needed && !is_present {
                return Err(self.invalid(
                    &format!("object.{key}"),
                    format!("missing, shape \"{name}\" needs it"),
                ));
            }
        }
        // Presence was checked above, so the unwrap_or defaults are never used.
        let width = || self.positive("object.width", raw.width.unwrap_or_default());
        let height = || self.positive("object.height", raw.height.unwrap_or_default());
        let radius = || self.positive("object.radius", raw.radius.unwrap_or_default());
        let shape = match raw.shape {
            ShapeKind::Box => Shape::Box {
                width: width()?,
                height: height()?,
            },
            ShapeKind::Cylinder => Shape::Cylinder { radius: radius()? },
            ShapeKind::Sphere => Shape::Sphere { radius: radius()? },
            ShapeKind::Parallelogram => Shape::Parallelogram {
                width: width()?,
                height: height()?,
                skew: self.skew(raw.skew_deg.unwrap_or_default())?,
            },
            ShapeKind::Spline => Shape::Spline {
                points: self.outline(raw.points.as_deref().unwrap_or_default())?,
            },
        };
        // The model's outline construction has the last word: a scenario that loads is one the
        // planner and the simulator can build (e.g. a spline star-shaped about the given origin
        // but not about its own centroid, where the model puts the polar origin, is refused here).
        if let Err(reason) = shape.outline() {
            let key = if raw.shape == ShapeKind::Spline {
                "object.points"
            } else {
                "object"
            };
            return Err(self.invalid(
                key,
                format!("the model cannot build this outline: {reason}"),
            ));
        }
        Ok(shape)
    }

    fn skew(&self, skew_deg: f64) -> Result<f64> {
        let key = "object.skew_deg";
        if self.finite(key, skew_deg)?.abs() < 90.0 {
            Ok(skew_deg.to_radians())
        } else {
            Err(self.invalid(
                key,
                format!("must lie in (-90, 90) degrees, got {skew_deg}"),
            ))
        }
    }

    fn outline(&self, points: &[[f64; 2]]) -> Result<Vec<[f64; 2]>> {
        let key = "object.points";
        if points.len() < 3 {
            return Err(self.invalid(
                key,
                format!("needs at least 3 points, got {}", points.len()),
            ));
        }
        for (i, point) in points.iter().enumerate() {
            for (j, &coordinate) in point.iter().enumerate() {
                self.finite(&format!("{key}[{i}][{j}]"), coordinate)?;
            }
        }
        if let Some(i) = outline::first_degenerate_edge(points) {
            let next = (i + 1) % points.len();
            let (first, repeat) = (i.min(next), i.max(next));
            return Err(self.invalid(
                &format!("{key}[{repeat}]"),
                format!(
                    "repeats {key}[{first}]; give each point once (the outline closes by itself)"
                ),
            ));
        }
        let area = outline::signed_area(points);
        if area <= 0.0 {
            return Err(self.invalid(
                key,
                format!(
                    "outline must run counter-clockwise (signed area must be positive), got {area:.6} m^2"
                ),
            ));
        }
        if let Some((i, j)) = outline::first_crossing(points) {
            return Err(self.invalid(
                key,
                format!(
                    "outline crosses itself: edge {i} meets edge {j} (edge k joins points k and k+1)"
                ),
            ));
        }
        if let Some(i) = outline::first_edge_not_ccw_about_origin(points) {
            let next = (i + 1) % points.len();
            return Err(self.invalid(
                key,
                format!(
                    "outline must be star-shaped about the origin (the CoM): seen from it, \
                     points {i} -> {next} do not turn counter-clockwise"
                ),
            ));
        }
        Ok(points.to_vec())
    }

    fn partner(&self, raw: &RawPartner, time_limit_s: f64) -> Result<PartnerSpec> {
        let stiffness = self.gains("partner.stiffness", raw.stiffness)?;
        let damping = self.gains("partner.damping", raw.damping)?;
        let load_share = self.load_share("partner.load_share", raw.load_share)?;
        let max_force_n = self.bound("partner.max_force_n", raw.max_force_n)?;
        let max_torque_nm = self.bound("partner.max_torque_nm", raw.max_torque_nm)?;
        let mut changes: Vec<IntentChange> = Vec::with_capacity(raw.change.len());
        for (i, change) in raw.change.iter().enumerate() {
            let previous = changes.last().map(|c| c.at_s);
            changes.push(self.change(i, change, previous, time_limit_s)?);
        }
        Ok(PartnerSpec {
            stiffness,
            damping,
            load_share,
            max_force_n,
            max_torque_nm,
            changes,
        })
    }

    /// A bound of the partner's wrench: positive; `inf` (no bound) allowed.
    fn bound(&self, key: &str, value: f64) -> Result<f64> {
        if value > 0.0 {
            Ok(value)
        } else {
            Err(self.invalid(
                key,
                format!("must be positive (a person's strength; inf: no bound), got {value}"),
            ))
        }
    }

    fn load_share(&self, key: &str, value: f64) -> Result<f64> {
        let load_share = self.finite(key, value)?;
        if !(0.0..=1.0).contains(&load_share) {
            return Err(self.invalid(key, format!("must lie in [0, 1], got {load_share}")));
        }
        Ok(load_share)
    }

    fn human(&self, raw: &RawHuman, partner: &PartnerSpec) -> Result<HumanSpec> {
        Ok(HumanSpec {
            stiffness: raw
                .stiffness
                .map_or(Ok(partner.stiffness), |g| self.gains("human.stiffness", g))?,
            damping: raw
                .damping
                .map_or(Ok(partner.damping), |g| self.gains("human.damping", g))?,
            load_share: raw.load_share.map_or(Ok(partner.load_share), |v| {
                self.load_share("human.load_share", v)
            })?,
            max_force_n: raw.max_force_n.map_or(Ok(partner.max_force_n), |v| {
                self.bound("human.max_force_n", v)
            })?,
            max_torque_nm: raw.max_torque_nm.map_or(Ok(partner.max_torque_nm), |v| {
                self.bound("human.max_torque_nm", v)
            })?,
        })
    }

    fn change(
        &self,
        index: usize,
        raw: &RawChange,
        previous_at_s: Option<f64>,
        time_limit_s: f64,
    ) -> Result<IntentChange> {
        let prefix = format!("partner.change[{index}]");
        let at_key = format!("{prefix}.at_s");
        let at_s = self.non_negative(&at_key, raw.at_s)?;
        if let Some(previous) = previous_at_s.filter(|&previous| at_s <= previous) {
            return Err(self.invalid(
                &at_key,
                format!(
                    "changes must be strictly increasing in time: partner.change[{}].at_s = {previous}, got {at_s}",
                    index - 1
                ),
            ));
        }
        if at_s > time_limit_s {
            return Err(self.invalid(
                &at_key,
                format!("must not be after sim.time_limit_s = {time_limit_s}, got {at_s}"),
            ));
        }
        Ok(IntentChange {
            at_s,
            goal: self.pose(&format!("{prefix}.goal"), raw.goal)?,
            stiffness: raw
                .stiffness
                .map(|g| self.gains(&format!("{prefix}.stiffness"), g))
                .transpose()?,
            damping: raw
                .damping
                .map(|g| self.gains(&format!("{prefix}.damping"), g))
                .transpose()?,
        })
    }

    fn planner(&self, raw: &RawPlanner) -> Result<PlannerParams> {
        let key = "planner.orientation_step_deg";
        let step_deg = self.positive(key, raw.orientation_step_deg)?;
        let count = 360.0 / step_deg;
        if count.round() < 1.0 || (count - count.round()).abs() > WHOLE_NUMBER_RTOL * count {
            return Err(self.invalid(
                key,
                format!("must divide 360 degrees into a whole number of steps, got {step_deg}"),
            ));
        }
        Ok(PlannerParams {
            orientation_step: step_deg.to_radians(),
            contacts_per_hand: self
                .at_least_two("planner.contacts_per_hand", raw.contacts_per_hand)?,
            knots_per_phase: self.at_least_two("planner.knots_per_phase", raw.knots_per_phase)?,
            contact_phase_max_s: self
                .positive("planner.contact_phase_max_s", raw.contact_phase_max_s)?,
            swing_phase_max_s: self.positive("planner.swing_phase_max_s", raw.swing_phase_max_s)?,
        })
    }

    fn sim(&self, raw: RawSim) -> Result<SimParams> {
        let timestep_s = self.positive("sim.timestep_s", raw.timestep_s)?;
        let rate_key = "sim.control_rate_hz";
        let control_rate_hz = self.positive(rate_key, raw.control_rate_hz)?;
        let steps = 1.0 / (control_rate_hz * timestep_s);
        if steps.round() < 1.0 || (steps - steps.round()).abs() > WHOLE_NUMBER_RTOL * steps {
            return Err(self.invalid(
                rate_key,
                format!(
                    "the control period must be a whole number of timesteps (sim.timestep_s = {timestep_s}), got {control_rate_hz} Hz = {steps:.4} timesteps"
                ),
            ));
        }
        if let Some(url) = &raw.lcm_url {
            let url_key = "sim.lcm_url";
            let Some(scheme) = LCM_SCHEMES.iter().find(|s| url.starts_with(*s)) else {
                return Err(self.invalid(
                    url_key,
                    format!("must start with udpm://, memq:// or file://, got \"{url}\""),
                ));
            };
            if *scheme == "file://" && url.len() == scheme.len() {
                return Err(self.invalid(url_key, "file:// needs a log file path"));
            }
        }
        Ok(SimParams {
            timestep_s,
            control_rate_hz,
            pacing: raw.pacing,
            realtime_factor: self.positive("sim.realtime_factor", raw.realtime_factor)?,
            time_limit_s: self.positive("sim.time_limit_s", raw.time_limit_s)?,
            lcm_url: raw.lcm_url,
            noise: raw.noise.map(|n| self.noise(n)).transpose()?,
        })
    }

    /// `[sim.noise]` as read, every deviation and the latency checked not to be negative.
    fn noise(&self, noise: SensorNoise) -> Result<SensorNoise> {
        let axes = [
            ("wrist_force_n", noise.wrist_force_n),
            ("wrist_torque_nm", noise.wrist_torque_nm),
        ];
        for (key, values) in axes {
            for (i, v) in values.iter().enumerate() {
                self.non_negative(&format!("sim.noise.{key}[{i}]"), *v)?;
            }
        }
        let scalars = [
            ("object_position_m", noise.object_position_m),
            ("object_angle_rad", noise.object_angle_rad),
            ("object_latency_s", noise.object_latency_s),
            ("arm_joint_rad", noise.arm_joint_rad),
        ];
        for (key, v) in scalars {
            self.non_negative(&format!("sim.noise.{key}"), v)?;
        }
        Ok(noise)
    }

    fn success(&self, raw: &RawSuccess) -> Result<SuccessCriteria> {
        Ok(SuccessCriteria {
            orientation_tol: self
                .positive("success.orientation_tol_deg", raw.orientation_tol_deg)?
                .to_radians(),
            position_tol_m: self.positive("success.position_tol_m", raw.position_tol_m)?,
            drop_height_m: self.positive("success.drop_height_m", raw.drop_height_m)?,
        })
    }
}
