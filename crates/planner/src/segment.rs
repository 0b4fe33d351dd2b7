//! Cutting the outer level's path into HOLM segments (Sec. V-B, Fig. 8): a run of rotations
//! with both hands in contact is one Cnt&Cnt segment (rule a; HOLM has no limit on how far one
//! contact-contact primitive turns), and a regrasp of one hand is the pair Cnt&Cnt2Sw (the hand
//! breaks contact) then Cnt&Sw2Cnt (it makes contact at the new location), the other hand
//! holding contact throughout.

use dcm_holm::{Hand, Primitive, PrimitiveKind};
use dcm_search::{DyadicPlan, StepContact, Transition};

use crate::error::PlannerError;

/// One segment of the discrete path and the primitive that realizes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// The HOLM primitive (for the regrasp kinds, `hand` is the hand that changes contact).
    pub primitive: Primitive,
    /// Index of the path step the segment starts from.
    pub from_step: usize,
    /// Index of the path step the segment ends at.
    pub to_step: usize,
    /// The discrete target orientation (rad).
    pub goal_phi: f64,
    /// The discrete contacts at the target step `[left, right]`.
    pub goal_contacts: [StepContact; 2],
    /// Which outer-level search produced the path `from_step` and `to_step` index into (0 for
    /// the first; re-searches and replans count up).
    pub search: usize,
}

/// The segments of `path` in execution order. A transition where both hands swing at once has
/// no HOLM primitive (every swing is accompanied by a contact of the agent, Sec. V-B) and is
/// rejected.
pub fn segments(path: &DyadicPlan) -> Result<Vec<Segment>, PlannerError> {
    segments_with_runs(path, usize::MAX)
}

/// [`segments`] with at most `max_rotation_steps` rotations merged into one Cnt&Cnt segment
/// (at least 1). Why a bound: a Cnt&Cnt primitive has a fixed number of knots however far it
/// turns, so a long run spreads them thin; on the box, runs of 120-150 deg converged with a
/// re-integration error of 11-15 mm, beyond the verifier's 10 mm, while runs of 60 deg pass.
pub fn segments_with_runs(
    path: &DyadicPlan,
    max_rotation_steps: usize,
) -> Result<Vec<Segment>, PlannerError> {
    let mut out: Vec<Segment> = Vec::new();
    for (k, step) in path.steps.iter().enumerate().skip(1) {
        let goal_contacts = [step.left, step.right];
        let transition = step.transition.ok_or_else(|| PlannerError::Unsupported {
            step: k,
            reason: "consecutive path states are not one transition apart".into(),
        })?;
        let segment = |kind, hand| Segment {
            primitive: Primitive::new(kind, hand),
            from_step: k - 1,
            to_step: k,
            goal_phi: step.phi,
            goal_contacts,
            search: 0,
        };
        match transition {
            Transition::Rotate => match out.last_mut() {
                Some(last)
                    if last.primitive.kind == PrimitiveKind::CntCnt
                        && last.to_step == k - 1
                        && last.to_step - last.from_step < max_rotation_steps =>
                {
                    last.to_step = k;
                    last.goal_phi = step.phi;
                    last.goal_contacts = goal_contacts;
                }
                _ => out.push(segment(PrimitiveKind::CntCnt, Hand::Left)),
            },
            Transition::RegraspLeft | Transition::RegraspRight => {
                let hand = if transition == Transition::RegraspLeft {
                    Hand::Left
                } else {
                    Hand::Right
                };
                out.push(segment(PrimitiveKind::CntCnt2Sw, hand));
                out.push(segment(PrimitiveKind::CntSw2Cnt, hand));
            }
            Transition::RegraspBoth => {
                return Err(PlannerError::Unsupported {
                    step: k,
                    reason: "both hands swing at once; HOLM has no primitive without an agent \
                             contact (disable `allow_both_regrasp` in the outer level)"
                        .into(),
                });
            }
        }
    }
    Ok(out)
}

/// Makes `segments` (of `path`, found by search `search`) end at `goal_phi`, the task's exact
/// goal orientation (the search's goal is the grid orientation nearest it): the last rotation
/// aims there, and a path that ends with no rotation gets one at its last step. Nothing changes
/// when the path already ends at `goal_phi`.
pub fn aim_at_exact_goal(
    segments: &mut Vec<Segment>,
    path: &DyadicPlan,
    search: usize,
    goal_phi: f64,
) {
    let Some(last_step) = path.steps.last() else {
        return;
    };
    if (last_step.phi - goal_phi).abs() <= 1e-12 {
        return;
    }
    match segments.last_mut() {
        Some(last) if last.primitive.kind == PrimitiveKind::CntCnt => last.goal_phi = goal_phi,
        _ => {
            let at = path.steps.len() - 1;
            segments.push(Segment {
                primitive: Primitive::new(PrimitiveKind::CntCnt, Hand::Left),
                from_step: at,
                to_step: at,
                goal_phi,
                goal_contacts: [last_step.left, last_step.right],
                search,
            });
        }
    }
}

/// Where one hand is at a segment boundary: read from the last knot of the segment before, so
/// the next segment starts where the previous one actually ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HandState {
    /// In contact at polar angle `beta` (object frame).
    Contact { beta: f64 },
    /// Away from the surface at this polar position (object frame).
    Swing {
        contact: dcm_model::PolarContact<f64>,
    },
}

impl HandState {
    /// The polar angle of the hand.
    pub fn beta(&self) -> f64 {
        match self {
            HandState::Contact { beta } => *beta,
            HandState::Swing { contact } => contact.beta,
        }
    }
}

/// `target` shifted by whole turns to the branch nearest `from`: the swing then takes the
/// short way round, as the outer level's outline distance does.
pub fn nearest_branch(target: f64, from: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    target + ((from - target) / tau).round() * tau
}
