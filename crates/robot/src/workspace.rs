//! Workspace export: box bounds of the contact positions each hand can reach, from the robot model,
//! for the planner's arms-workspace constraint `c_i^k in psi_c` (eq. 14, "simple box bounds") and
//! the outer level's hand limits — so the planning limits come from the robot, not from guesses.
//!
//! A grid over the task plane (world y, z) at the contact depth is explored outward from a seed
//! next to the object, each point solved warm from its reached neighbour, with the base held where
//! it stands (the plan is made for the robot's current stance) and the palm facing the object's
//! centre (the radial direction, which a convex object's normal is close to near its sides). A
//! point counts as reachable when the solve ends within 1 mm and 1 degree. Reported per hand: the
//! largest axis-aligned box of grid points that are all reachable (`inner`: safe as a constraint)
//! and the bounding box of every reachable point (`hull`: where nothing outside is reachable).

use std::collections::VecDeque;

use serde::Serialize;

use crate::RobotError;
use crate::ik::{Hand, PalmTarget, WholeBodyIk};

/// The grid and the stance the workspace is computed for.
#[derive(Clone, Debug, PartialEq)]
pub struct WorkspaceOptions {
    /// World x of the contacts, the plane the hands work in (m).
    pub contact_x: f64,
    /// The object's centre in the task plane `[y, z]`; palms face it (m).
    pub centre: [f64; 2],
    /// Start of the exploration: this far from the centre along world y, +y for the left hand and
    /// -y for the right (m).
    pub seed_offset: f64,
    /// Grid extent along world y and z (m).
    pub y_range: [f64; 2],
    pub z_range: [f64; 2],
    /// Grid spacing (m).
    pub spacing: f64,
    /// Configuration whose base pose is held (also the first solve's start).
    pub stance: Option<Vec<f64>>,
}

impl Default for WorkspaceOptions {
    fn default() -> Self {
        Self {
            contact_x: 1.36 - 0.48 + 0.15,
            centre: [0.0, 1.13],
            seed_offset: 0.3,
            y_range: [-1.2, 1.2],
            z_range: [0.2, 2.2],
            spacing: 0.04,
            stance: None,
        }
    }
}

/// Reachable contact positions of one hand, as box bounds in the task plane `[min, max]` (m).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct HandWorkspace {
    #[serde(skip)]
    pub hand: Hand,
    /// Largest box of grid points that are all reachable: world y bounds.
    pub inner_y: [f64; 2],
    /// The same box: world z bounds.
    pub inner_z: [f64; 2],
    /// Bounding box of every reachable grid point: world y bounds.
    pub hull_y: [f64; 2],
    /// The same: world z bounds.
    pub hull_z: [f64; 2],
    /// Number of reachable grid points.
    pub reachable_points: usize,
}

/// Reachability tolerance of a grid point.
const REACH_POSITION: f64 = 1e-3;
const REACH_ANGLE: f64 = 1.0 * std::f64::consts::PI / 180.0;

/// The radial palm target at plane point `[y, z]`, or `None` at the centre itself.
pub fn radial_target(options: &WorkspaceOptions, y: f64, z: f64) -> Option<PalmTarget> {
    let (dy, dz) = (y - options.centre[0], z - options.centre[1]);
    if dy.hypot(dz) < 1e-9 {
        return None;
    }
    Some(PalmTarget {
        position: [options.contact_x, y, z],
        surface_normal: [0.0, dy, dz],
    })
}

/// The workspace of both hands (`[left, right]`).
pub fn hand_workspaces(
    ik: &WholeBodyIk,
    options: &WorkspaceOptions,
) -> Result<[HandWorkspace; 2], RobotError> {
    let grid = Grid::new(options)?;
    let stance = options.stance.clone().unwrap_or_else(|| ik.home());
    let left = explore(ik, options, &grid, &stance, Hand::Left)?;
    let right = explore(ik, options, &grid, &stance, Hand::Right)?;
    Ok([left, right])
}

#[derive(Debug)]
struct Grid {
    ny: usize,
    nz: usize,
    y0: f64,
    z0: f64,
    h: f64,
}

impl Grid {
    fn new(o: &WorkspaceOptions) -> Result<Self, RobotError> {
        if !(o.spacing.is_finite() && o.spacing > 0.0) {
            return Err(RobotError::InvalidInput {
                what: "workspace grid spacing",
                value: o.spacing,
            });
        }
        for range in [o.y_range, o.z_range] {
            if !(range[0].is_finite() && range[1].is_finite() && range[1] > range[0]) {
                return Err(RobotError::InvalidInput {
                    what: "workspace range upper bound",
                    value: range[1],
                });
            }
        }
        let count = |r: [f64; 2]| ((r[1] - r[0]) / o.spacing + 1e-9).floor() as usize + 1;
        Ok(Self {
            ny: count(o.y_range),
            nz: count(o.z_range),
            y0: o.y_range[0],
            z0: o.z_range[0],
            h: o.spacing,
        })
    }

    fn y(&self, i: usize) -> f64 {
        self.y0 + i as f64 * self.h
    }

    fn z(&self, j: usize) -> f64 {
        self.z0 + j as f64 * self.h
    }

    fn nearest(&self, y: f64, z: f64) -> (usize, usize) {
        let i = ((y - self.y0) / self.h)
            .round()
            .clamp(0.0, (self.ny - 1) as f64) as usize;
        let j = ((z - self.z0) / self.h)
            .round()
            .clamp(0.0, (self.nz - 1) as f64) as usize;
        (i, j)
    }
}

fn explore(
    ik: &WholeBodyIk,
    options: &WorkspaceOptions,
    grid: &Grid,
    stance: &[f64],
    hand: Hand,
) -> Result<HandWorkspace, RobotError> {
    let h = hand.index();
    let sign = if hand == Hand::Left { 1.0 } else { -1.0 };
    let seed = grid.nearest(
        options.centre[0] + sign * options.seed_offset,
        options.centre[1],
    );
    let mut reachable = vec![false; grid.ny * grid.nz];
    let mut visited = vec![false; grid.ny * grid.nz];
    let mut queue = VecDeque::new();
    visited[seed.0 * grid.nz + seed.1] = true;
    queue.push_back((seed, stance.to_vec()));
    while let Some(((i, j), start)) = queue.pop_front() {
        let Some(target) = radial_target(options, grid.y(i), grid.z(j)) else {
            continue;
        };
        let mut active = [false; 2];
        active[h] = true;
        let solution = ik.solve_with(&start, &[target; 2], active, true)?;
        let e = solution.errors[h];
        if e.position > REACH_POSITION || e.angle > REACH_ANGLE {
            continue;
        }
        reachable[i * grid.nz + j] = true;
        let neighbours = [
            (i.wrapping_sub(1), j),
            (i + 1, j),
            (i, j.wrapping_sub(1)),
            (i, j + 1),
        ];
        for (a, b) in neighbours {
            if a < grid.ny && b < grid.nz && !visited[a * grid.nz + b] {
                visited[a * grid.nz + b] = true;
                queue.push_back(((a, b), solution.q.clone()));
            }
        }
    }
    let cells: Vec<(usize, usize)> = (0..grid.ny)
        .flat_map(|i| (0..grid.nz).map(move |j| (i, j)))
        .filter(|&(i, j)| reachable[i * grid.nz + j])
        .collect();
    if cells.is_empty() {
        return Err(RobotError::InvalidInput {
            what: "workspace seed (unreachable) y",
            value: grid.y(seed.0),
        });
    }
    let bound = |values: &mut dyn Iterator<Item = f64>| {
        values.fold([f64::INFINITY, f64::NEG_INFINITY], |[lo, hi], v| {
            [lo.min(v), hi.max(v)]
        })
    };
    let hull_y = bound(&mut cells.iter().map(|&(i, _)| grid.y(i)));
    let hull_z = bound(&mut cells.iter().map(|&(_, j)| grid.z(j)));
    let (i0, i1, j0, j1) = largest_rectangle(&reachable, grid.ny, grid.nz);
    Ok(HandWorkspace {
        hand,
        inner_y: [grid.y(i0), grid.y(i1)],
        inner_z: [grid.z(j0), grid.z(j1)],
        hull_y,
        hull_z,
        reachable_points: cells.len(),
    })
}

/// Largest-area all-true rectangle `(i0, i1, j0, j1)` (inclusive) of a row-major `ny x nz` mask,
/// by the histogram method: for each row `i`, `height[j]` counts the true cells ending at `i`.
fn largest_rectangle(mask: &[bool], ny: usize, nz: usize) -> (usize, usize, usize, usize) {
    let mut height = vec![0usize; nz];
    let mut best = (0usize, (0, 0, 0, 0));
    for i in 0..ny {
        for j in 0..nz {
            height[j] = if mask[i * nz + j] { height[j] + 1 } else { 0 };
        }
        let mut stack: Vec<usize> = Vec::new();
        for j in 0..=nz {
            let hj = if j < nz { height[j] } else { 0 };
            while let Some(&top) = stack.last() {
                if height[top] <= hj {
                    break;
                }
                stack.pop();
                let left = stack.last().map_or(0, |&s| s + 1);
                let area = height[top] * (j - left);
                if area > best.0 {
                    best = (area, (i + 1 - height[top], i, left, j - 1));
                }
            }
            stack.push(j);
        }
    }
    best.1
}

#[cfg(test)]
mod tests {
    use super::largest_rectangle;

    #[test]
    fn largest_rectangle_finds_the_block_not_the_long_strip() {
        // 4 x 5 mask: a 3 x 3 block (area 9) and a 1 x 5 strip in row 3 (area 5).
        let rows = ["11100", "11100", "11101", "11111"];
        let mask: Vec<bool> = rows
            .iter()
            .flat_map(|r| r.chars().map(|c| c == '1'))
            .collect();
        assert_eq!(largest_rectangle(&mask, 4, 5), (0, 3, 0, 2));
    }
}
