//! Built HOLM primitives kept from one plan to the next.
//!
//! Building a primitive (its transcription, sparsity patterns and local derivative functions)
//! costs several milliseconds; every value in it, the object and partner included, is a
//! parameter ([`dcm_holm::task::Task`]). So a planner that runs for a session builds each of the
//! bilevel loop's primitives once, at start-up ([`PrimitiveLibrary::prepare`]), and every plan
//! and replan only sets values: the first segment of a plan then costs a search and a solve,
//! not a build.

use std::collections::HashMap;
use std::f64::consts::FRAC_PI_2;
use std::time::{Duration, Instant};

use dcm_holm::HolmError;
use dcm_holm::primitive::{Hand, Primitive, PrimitiveKind};
use dcm_holm::settings::hand_starts;
use dcm_holm::solve::HolmPrimitive;
use dcm_holm::task::{GoalTolerance, HandStart, Settings, Task};
use dcm_model::{PartnerModel, Pose, RigidObject};

/// The primitives the bilevel loop maps segments to ([`crate::segment`]): both hands rotating,
/// and either hand breaking or making contact while the other holds.
pub fn loop_primitives() -> [Primitive; 5] {
    [
        Primitive::new(PrimitiveKind::CntCnt, Hand::Left),
        Primitive::new(PrimitiveKind::CntCnt2Sw, Hand::Left),
        Primitive::new(PrimitiveKind::CntCnt2Sw, Hand::Right),
        Primitive::new(PrimitiveKind::CntSw2Cnt, Hand::Left),
        Primitive::new(PrimitiveKind::CntSw2Cnt, Hand::Right),
    ]
}

/// Built primitives of one [`Settings`] (the structure a build fixes), by primitive.
#[derive(Default)]
pub struct PrimitiveLibrary {
    settings: Option<Settings>,
    primitives: HashMap<Primitive, HolmPrimitive>,
    build_time: Duration,
}

impl std::fmt::Debug for PrimitiveLibrary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PrimitiveLibrary")
            .field("settings", &self.settings)
            .field("built", &self.primitives.keys().collect::<Vec<_>>())
            .field("build_time", &self.build_time)
            .finish()
    }
}

impl PrimitiveLibrary {
    /// An empty library: primitives are built on first use.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of built primitives.
    pub fn len(&self) -> usize {
        self.primitives.len()
    }

    /// Wall time spent building, over the library's life.
    pub fn build_time(&self) -> Duration {
        self.build_time
    }

    /// Whether nothing is built yet.
    pub fn is_empty(&self) -> bool {
        self.primitives.is_empty()
    }

    /// Builds every primitive of [`loop_primitives`] under `settings` that is not built yet,
    /// with nominal values for `object` and `partner` (any task's values replace them).
    pub fn prepare(
        &mut self,
        settings: Settings,
        object: &RigidObject,
        partner: &PartnerModel,
    ) -> Result<(), HolmError> {
        for primitive in loop_primitives() {
            let task = nominal_task(&primitive, object, partner);
            self.primitive(primitive, settings, &task)?;
        }
        Ok(())
    }

    /// `primitive` under `settings` with `task`'s values: the built one if there is one, else a
    /// new build. Other settings than the library's drop every built primitive first.
    pub fn primitive(
        &mut self,
        primitive: Primitive,
        settings: Settings,
        task: &Task,
    ) -> Result<&mut HolmPrimitive, HolmError> {
        if self.settings != Some(settings) {
            self.primitives.clear();
            self.settings = Some(settings);
        }
        match self.primitives.entry(primitive) {
            std::collections::hash_map::Entry::Occupied(entry) => {
                let holm = entry.into_mut();
                holm.set_task(task)?;
                Ok(holm)
            }
            std::collections::hash_map::Entry::Vacant(entry) => {
                let begun = Instant::now();
                let built = HolmPrimitive::new(primitive, settings, task)?;
                self.build_time += begun.elapsed();
                Ok(entry.insert(built))
            }
        }
    }
}

/// A task at rest that `primitive` accepts: contact hands below the object, a swinging hand
/// beside it.
fn nominal_task(primitive: &Primitive, object: &RigidObject, partner: &PartnerModel) -> Task {
    let hands = hand_starts(primitive, object).map(|start| match start {
        HandStart::FreeContact => HandStart::Contact { beta: -FRAC_PI_2 },
        other => other,
    });
    Task {
        object: object.description().clone(),
        start: Pose::default(),
        start_velocity: Pose::default(),
        goal: Pose::default(),
        goal_velocity: Pose::default(),
        partner: *partner,
        hands,
        total_time: 5.0,
        goal_tolerance: GoalTolerance::default(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dcm_search::box_task;

    #[test]
    fn prepare_builds_each_loop_primitive_once_and_new_settings_rebuild() {
        let object = box_task::paper_box().unwrap();
        let partner = box_task::carrying_follower(FRAC_PI_2).unwrap();
        let settings = Settings::default();
        let mut library = PrimitiveLibrary::new();
        assert!(library.is_empty());
        library.prepare(settings, &object, &partner).unwrap();
        assert_eq!(library.len(), loop_primitives().len());
        let spent = library.build_time();
        assert!(spent > Duration::ZERO);
        library.prepare(settings, &object, &partner).unwrap();
        assert_eq!(library.build_time(), spent, "nothing is built twice");

        let other = Settings {
            intervals_per_phase: settings.intervals_per_phase + 1,
            ..settings
        };
        let primitive = loop_primitives()[0];
        let task = nominal_task(&primitive, &object, &partner);
        let holm = library.primitive(primitive, other, &task).unwrap();
        assert_eq!(holm.primitive(), primitive);
        assert_eq!(
            library.len(),
            1,
            "the other settings' primitives are dropped"
        );
        assert!(library.build_time() > spent);
    }
}
