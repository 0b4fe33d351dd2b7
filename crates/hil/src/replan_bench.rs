//! The replanning benchmark (Sec. VIII-B3, Figs. 17/18 and 20): plan toward the partner's first
//! goal, hand out the first segment, during which the partner changes its mind, then replan
//! toward the new goal and time how long the first new segment and the whole new path take.
//!
//! The cases are the shipped goal-change scenarios (compiled in): the box turned toward 150 deg
//! whose goal becomes -55 deg, and the cylinder toward 90 deg whose goal becomes 180 deg.

use std::time::Instant;

use dcm_model::{ModelError, Plan};
use dcm_planner::{PlannerError, SegmentStatus, concatenate};
use dcm_scenario::Scenario;
use serde::Serialize;

use crate::planning::{
    JOIN_TOLERANCE, PlanningError, ends_at, inputs, make_partner_follower, partner_at,
    prepare_library,
};

/// One replanning case.
#[derive(Debug, Clone, Copy)]
pub struct Case {
    pub name: &'static str,
    /// The scenario's text and the name errors call it by.
    pub text: &'static str,
    pub origin: &'static str,
    /// Replace the scenario's partner by a follower in rotation who carries half the weight
    /// (K_phi = 0, D_phi = 1 N m s, load share 0.5: the planner tests' partner), keeping its
    /// goals and translational gains.
    pub follower: bool,
}

const BOX: &str = include_str!("../../../scenarios/box_goal_change.toml");
const CYLINDER: &str = include_str!("../../../scenarios/cylinder_goal_change.toml");

/// The cases: each scenario with its own partner, and again with the follower (with the
/// scenarios' leading partners the planner's outer level finds no start for the box and no
/// node to replan from for the cylinder).
pub const CASES: [Case; 4] = [
    Case {
        name: "box 150 -> -55 deg",
        text: BOX,
        origin: "box_goal_change.toml",
        follower: false,
    },
    Case {
        name: "box 150 -> -55 deg, follower",
        text: BOX,
        origin: "box_goal_change.toml",
        follower: true,
    },
    Case {
        name: "cylinder 90 -> 180 deg",
        text: CYLINDER,
        origin: "cylinder_goal_change.toml",
        follower: false,
    },
    Case {
        name: "cylinder 90 -> 180 deg, follower",
        text: CYLINDER,
        origin: "cylinder_goal_change.toml",
        follower: true,
    },
];

/// One case as `bench replan` reports it: every case appears, one that could not plan with
/// `planned: false` and the `reason`, one that did with what it measured.
#[derive(Debug, Clone, Serialize)]
pub struct CaseReport {
    pub case: &'static str,
    pub planned: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    #[serde(flatten)]
    pub outcome: Option<ReplanOutcome>,
}

impl CaseReport {
    /// Runs `case` ([`run_case`]) and reports it, a failure included.
    pub fn run(case: &Case) -> Self {
        match run_case(case) {
            Ok(outcome) => Self {
                case: case.name,
                planned: true,
                reason: None,
                outcome: Some(outcome),
            },
            Err(err) => Self {
                case: case.name,
                planned: false,
                reason: Some(err.to_string()),
                outcome: None,
            },
        }
    }
}

/// What one case that planned measured.
#[derive(Debug, Clone, Serialize)]
pub struct ReplanOutcome {
    /// From the goal change (the `replan` call) until the first new segment was ready (s).
    pub first_segment_s: f64,
    /// From the goal change until the whole new path was ready (s).
    pub full_s: f64,
    /// Plan time where the new plan takes over: the end of the first segment (s).
    pub takeover_s: f64,
    /// Segments handed out before the change, and of the new plan.
    pub segments_before: usize,
    pub segments_after: usize,
    /// Outer-level searches over the whole stream (first, re-searches, replan).
    pub searches: usize,
    /// Every segment converged and passed the verifier.
    pub all_converged: bool,
    /// The joined plan (old segments, then new) ends at the new goal within the tolerances.
    pub reaches_new_goal: bool,
}

/// Why a case could not run (the case's name stands beside it in the report).
#[derive(Debug, thiserror::Error)]
pub enum ReplanError {
    #[error(transparent)]
    Scenario(dcm_scenario::ScenarioError),
    #[error("the scenario has no goal change")]
    NoChange,
    #[error(transparent)]
    Planning(PlanningError),
    #[error("partner: {0}")]
    Partner(ModelError),
    #[error("planner: {0}")]
    Planner(PlannerError),
    #[error("the first plan has no segment")]
    EndedEarly,
    #[error("the replanned stream yielded no segment")]
    NoNewSegment,
}

/// Runs one case: plans toward the first goal, takes the first segment, then replans toward
/// the scenario's first goal change with the partner of that change.
pub fn run_case(c: &Case) -> Result<ReplanOutcome, ReplanError> {
    let mut scenario = Scenario::from_str(c.text, c.origin).map_err(ReplanError::Scenario)?;
    if c.follower {
        make_partner_follower(&mut scenario);
    }
    let change = scenario
        .partner
        .changes
        .first()
        .ok_or(ReplanError::NoChange)?
        .clone();
    let mut planned = inputs(&scenario).map_err(ReplanError::Planning)?;
    let planner = ReplanError::Planner;
    let library = prepare_library(&planned).map_err(ReplanError::Planning)?;
    let mut stream = dcm_planner::plan_with(
        &planned.object,
        &planned.partner,
        planned.config.clone(),
        &planned.task,
        library,
    )
    .map_err(planner)?;
    // The goal changes while the first segment executes; the new plan takes over at its end.
    let first = stream
        .next()
        .ok_or(ReplanError::EndedEarly)?
        .map_err(planner)?;
    let mut converged = first.status == SegmentStatus::Converged;
    let mut plans: Vec<Plan> = vec![first.plan];
    let segments_before = plans.len();
    let takeover_s = stream.time_reached();
    let partner = partner_at(&scenario, change.at_s).map_err(ReplanError::Partner)?;

    let begun = Instant::now();
    stream.replan(change.goal.phi, partner).map_err(planner)?;
    let mut first_segment = None;
    for result in stream.by_ref() {
        let result = result.map_err(planner)?;
        first_segment.get_or_insert_with(|| begun.elapsed());
        converged &= result.status == SegmentStatus::Converged;
        plans.push(result.plan);
    }
    let full = begun.elapsed();
    let first_segment = first_segment.ok_or(ReplanError::NoNewSegment)?;
    let joined = concatenate(&plans, JOIN_TOLERANCE).map_err(planner)?;
    planned.goal = change.goal;
    Ok(ReplanOutcome {
        first_segment_s: first_segment.as_secs_f64(),
        full_s: full.as_secs_f64(),
        takeover_s,
        segments_before,
        segments_after: plans.len() - segments_before,
        searches: stream.searches(),
        all_converged: converged,
        reaches_new_goal: ends_at(
            &joined,
            &planned.goal,
            planned.orientation_tol,
            planned.position_tol,
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_case_that_cannot_plan_is_reported_with_its_reason() {
        let case = Case {
            name: "box 90 deg, no goal change",
            text: include_str!("../../../scenarios/box_90deg.toml"),
            origin: "box_90deg.toml",
            follower: false,
        };
        let report = CaseReport::run(&case);
        let json = serde_json::to_value(&report).unwrap();
        assert_eq!(json["case"], "box 90 deg, no goal change");
        assert_eq!(json["planned"], false);
        assert_eq!(json["reason"], "the scenario has no goal change");
        assert!(json.get("first_segment_s").is_none(), "{json}");
    }
}
