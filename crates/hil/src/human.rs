//! The simulated human: the partner of eq. (27), `K^p o (y*_N - y) + D^p o (ydot*_N - ydot)`
//! plus its constant lift `load_share m g`, each component saturated at a person's strength
//! (`max_force_n`, `max_torque_nm`) exactly as the planner's partner model is
//! ([`PartnerModel::wrench`]), following the scenario's goal and its timed changes of
//! intention.
//!
//! What the human tells (the paper's oracle of the partner's intent, Sec. VI: the planner's
//! partner model) and how it acts are kept apart: it tells the scenario's `[partner]` model with
//! its changes, and acts with the same gains unless the scenario's `[human]` table gives gains
//! of its own, which then hold throughout while the goals still change (a planner whose partner
//! model is wrong).

use dcm_model::{ModelError, PartnerModel, Pose, RigidBody, Velocity, Wrench};
use dcm_scenario::Scenario;

use crate::planning::{object, partner_at};

/// One stretch of the scenario with one intention: from `since_s` on, the human tells `told`
/// and acts with `acting`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Intention {
    since_s: f64,
    told: PartnerModel,
    acting: PartnerModel,
}

/// How the partner holds the object still while the robot grasps it (before the robot's first
/// plan takes over): a stiff grip on the start pose that also carries the object's weight.
/// ASSUMPTION: stiff enough that the palms closing on the object move it by millimetres,
/// damped near critically for the box's 10 kg and 0.44 kg m^2. This hold is not bounded by
/// the partner's strength (it stands for the object resting on its start support until the
/// robot holds it, not for eq. 27).
pub const HOLD_STIFFNESS: [f64; 3] = [5e3, 5e3, 500.0];
pub const HOLD_DAMPING: [f64; 3] = [300.0, 300.0, 30.0];

/// The partner of a scenario over its whole run.
#[derive(Debug, Clone)]
pub struct SimulatedHuman {
    body: RigidBody,
    start: Pose<f64>,
    /// Ordered by `since_s`, the first from 0.
    intentions: Vec<Intention>,
}

impl SimulatedHuman {
    /// The human of `scenario`: its object's mass and the intentions of its `[partner]`
    /// (with `[human]`'s gains for acting, if given).
    pub fn new(scenario: &Scenario) -> Result<Self, ModelError> {
        let body = *object(scenario)?.body();
        let starts =
            std::iter::once(0.0).chain(scenario.partner.changes.iter().map(|change| change.at_s));
        let intentions = starts
            .map(|since_s| {
                let told = partner_at(scenario, since_s)?;
                let acting = match &scenario.human {
                    None => told,
                    Some(h) => PartnerModel {
                        stiffness: [h.stiffness.x, h.stiffness.z, h.stiffness.phi],
                        damping: [h.damping.x, h.damping.z, h.damping.phi],
                        load_share: h.load_share,
                        max_force_n: h.max_force_n,
                        max_torque_nm: h.max_torque_nm,
                        ..told
                    },
                };
                acting.validate()?;
                Ok(Intention {
                    since_s,
                    told,
                    acting,
                })
            })
            .collect::<Result<Vec<_>, ModelError>>()?;
        Ok(Self {
            body,
            start: Pose::new(scenario.start.x, scenario.start.z, scenario.start.phi),
            intentions,
        })
    }

    /// The wrench with which the partner holds the object at its start pose while the robot
    /// grasps it: `K_h (y_0 - y) - D_h ydot` plus the object's weight, unbounded (see
    /// [`HOLD_STIFFNESS`]).
    pub fn hold(&self, pose: &Pose<f64>, velocity: &Velocity<f64>) -> Wrench<f64> {
        let (y0, y, v) = (self.start.to_array(), pose.to_array(), velocity.to_array());
        let w: [f64; 3] =
            std::array::from_fn(|i| HOLD_STIFFNESS[i] * (y0[i] - y[i]) - HOLD_DAMPING[i] * v[i]);
        Wrench {
            fx: w[0],
            fz: w[1] + self.body.weight(),
            tau: w[2],
        }
    }

    /// Which intention holds at simulated time `t_s` (its index changes exactly when the
    /// intention does).
    pub fn intention_index(&self, t_s: f64) -> usize {
        self.intentions
            .iter()
            .rposition(|i| i.since_s <= t_s)
            .unwrap_or(0)
    }

    /// The intention in effect at `t_s` as the human tells it: the partner model the planner is
    /// given, and the time it took effect (s).
    pub fn told(&self, t_s: f64) -> (PartnerModel, f64) {
        let i = &self.intentions[self.intention_index(t_s)];
        (i.told, i.since_s)
    }

    /// The wrench `lambda` of eq. (27), bounded as a person's is, the human applies at `t_s` to
    /// the object at `pose` moving with `velocity` (at its centre of mass, in the task plane).
    pub fn wrench(&self, t_s: f64, pose: &Pose<f64>, velocity: &Velocity<f64>) -> Wrench<f64> {
        self.intentions[self.intention_index(t_s)]
            .acting
            .wrench(&self.body, pose, velocity)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shipped box task whose human is 30% softer than the planner's model, with a change of
    /// goal and stiffness at 4 s.
    fn scenario() -> Scenario {
        let text = format!(
            "{}\n[[partner.change]]\nat_s = 4.0\ngoal = [0.1, 1.13, -45.0]\nstiffness = [500.0, \
             500.0, 20.0]\n",
            include_str!("../../../scenarios/box_90deg_partner_model_off.toml")
        );
        Scenario::from_str(&text, "box_90deg_partner_model_off.toml").unwrap()
    }

    #[test]
    fn it_tells_the_partner_model_and_pulls_with_its_own_gains() {
        let human = SimulatedHuman::new(&scenario()).unwrap();
        assert_eq!(human.intention_index(3.999), 0);
        assert_eq!(human.intention_index(4.0), 1);
        let (before, since) = human.told(1.0);
        assert_eq!((before.stiffness, since), ([500.0, 500.0, 15.0], 0.0));
        let (after, since) = human.told(5.0);
        assert_eq!((after.stiffness[2], since), (20.0, 4.0));
        // At rest at the start pose only the springs toward the goal act (no load share).
        let rest = Pose::new(0.0, 1.13, 0.0);
        let early = human.wrench(1.0, &rest, &Pose::default());
        assert!((early.tau - 10.5 * std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!(
            early.fz.abs() < 1e-12 && early.fx.abs() < 1e-12,
            "{early:?}"
        );
        let late = human.wrench(5.0, &rest, &Pose::default());
        assert!(
            (late.tau + 10.5 * 45f64.to_radians()).abs() < 1e-12,
            "{late:?}"
        );
        assert!((late.fx - 350.0 * 0.1).abs() < 1e-12, "{late:?}");
        // Its own damping too: 42 N m s/rad against the model's 60, at 0.1 rad/s.
        let moving = human.wrench(1.0, &rest, &Pose::new(0.0, 0.0, 0.1));
        assert!((moving.tau - (early.tau - 4.2)).abs() < 1e-12);
    }

    /// box_90deg's leading spring asks K_phi pi/2 = 23.6 N m at the start. With a partner of
    /// 20 N m the human pulls with exactly the planner's bounded model, below 20 N m; a
    /// `[human]` bound of its own is the human's alone; the grasp hold is not bounded.
    #[test]
    fn it_pulls_with_the_models_bounded_wrench() {
        let text = include_str!("../../../scenarios/box_90deg.toml").replacen(
            "damping = [50.0, 50.0, 60.0]",
            "damping = [50.0, 50.0, 60.0]\nmax_torque_nm = 20.0",
            1,
        );
        let scenario = Scenario::from_str(&text, "box_90deg.toml").unwrap();
        let human = SimulatedHuman::new(&scenario).unwrap();
        let (model, _) = human.told(0.0);
        assert_eq!(model.max_torque_nm, 20.0);
        let (rest, still) = (Pose::new(0.0, 1.13, 0.0), Pose::default());
        let pulled = human.wrench(0.0, &rest, &still);
        assert_eq!(pulled, model.wrench(&human.body, &rest, &still));
        let asked = model.unbounded().wrench(&human.body, &rest, &still);
        assert!((asked.tau - 15.0 * std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!(pulled.tau > 16.0 && pulled.tau < 20.0, "{pulled:?}");
        let hold = human.hold(&Pose::new(0.0, 1.13, -0.1), &still);
        assert!((hold.tau - 50.0).abs() < 1e-9, "{hold:?}");

        let weaker = format!("{text}\n[human]\nmax_torque_nm = 12.0\n");
        let scenario = Scenario::from_str(&weaker, "box_90deg.toml").unwrap();
        let human = SimulatedHuman::new(&scenario).unwrap();
        assert_eq!(human.told(0.0).0.max_torque_nm, 20.0);
        let pulled = human.wrench(0.0, &rest, &still);
        assert!(pulled.tau > 9.6 && pulled.tau < 12.0, "{pulled:?}");
    }
}
