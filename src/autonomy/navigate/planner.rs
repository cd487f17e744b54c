//! [`Planner`]: A* on the inflated grid (the `pathfinding` crate's `astar`), then any-angle
//! smoothing by line-of-sight string pulling (the result Theta* would give on this grid, done
//! as a post-pass).
//!
//! - A*: 8-connected, no corner cutting past a lethal cell; a step costs its length × (1 +
//!   the entered cell's inflation penalty), in integer centimetre-like units (100 per cell,
//!   141 per diagonal); the octile heuristic is admissible since penalties are ≥ 0.
//! - Smoothing: from each kept point, the farthest later grid point in sight is kept next. A
//!   shortcut is in sight when every cell it passes through is not lethal *and* its smallest
//!   clearance is no less than the clearance of the grid path it replaces (less one cell): shortcuts
//!   never hug a door jamb closer than A* chose to, so paths stay in the middle of doorways.
//! - A start inside the inflation zone (but not on an obstacle), e.g. after the user steered
//!   close to a wall, leaves through the nearest free cell within [`PlannerParams::start_escape_m`].

use pathfinding::prelude::astar;

use super::costmap::Costmap;
use super::path::Path;

/// Why no path was planned.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    #[error("the {which} ({x_m:.2}, {y_m:.2}) m is outside the map")]
    Outside {
        which: &'static str,
        x_m: f64,
        y_m: f64,
    },
    #[error(
        "the {which} ({x_m:.2}, {y_m:.2}) m is in an obstacle or too close to one: clearance {clearance_m:.2} m, the base needs more than {needed_m:.2} m"
    )]
    Blocked {
        which: &'static str,
        x_m: f64,
        y_m: f64,
        clearance_m: f64,
        needed_m: f64,
    },
    #[error("no path from ({:.2}, {:.2}) to ({:.2}, {:.2}) m: the goal is unreachable in the inflated map", start[0], start[1], goal[0], goal[1])]
    Unreachable { start: [f64; 2], goal: [f64; 2] },
}

/// Planner settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlannerParams {
    /// How far (m) a start inside the inflation zone may be from the nearest free cell.
    pub start_escape_m: f64,
    /// Any-angle smoothing on (off: the raw 8-connected grid path).
    pub smooth: bool,
    /// How much less clearance (m) a shortcut may have than the grid path it replaces: one
    /// cell, since a diagonal line also touches the side cells of a diagonal grid path.
    pub smoothing_slack_m: f64,
}

impl Default for PlannerParams {
    fn default() -> Self {
        Self {
            start_escape_m: 0.4,
            smooth: true,
            smoothing_slack_m: 0.05,
        }
    }
}

/// Plans on one costmap.
#[derive(Clone, Debug)]
pub struct Planner {
    pub costmap: Costmap,
    pub params: PlannerParams,
}

const STRAIGHT: u32 = 100;
const DIAGONAL: u32 = 141;

impl Planner {
    pub fn new(costmap: Costmap, params: PlannerParams) -> Self {
        Self { costmap, params }
    }

    fn free_cell(&self, c: usize, r: usize) -> bool {
        !self.costmap.lethal[self.costmap.index(c, r)]
    }

    fn blocked(&self, which: &'static str, p: [f64; 2]) -> PlanError {
        PlanError::Blocked {
            which,
            x_m: p[0],
            y_m: p[1],
            clearance_m: self.costmap.clearance_m(p[0], p[1]),
            needed_m: self.costmap.params.inflation_radius_m,
        }
    }

    /// The nearest free cell to a start cell inside the inflation zone, within the escape
    /// distance; `None` if the start is on an obstacle or nothing free is near.
    fn escape(&self, c: usize, r: usize) -> Option<(usize, usize)> {
        let cm = &self.costmap;
        if cm.obstacle[cm.index(c, r)] {
            return None;
        }
        let k = (self.params.start_escape_m / cm.resolution_m).ceil() as i64;
        let mut best: Option<((usize, usize), i64)> = None;
        for dr in -k..=k {
            for dc in -k..=k {
                let d2 = dr * dr + dc * dc;
                if d2 > k * k {
                    continue;
                }
                let (cc, rr) = (c as i64 + dc, r as i64 + dr);
                if cc < 0 || rr < 0 || cc >= cm.width as i64 || rr >= cm.height as i64 {
                    continue;
                }
                let (cc, rr) = (cc as usize, rr as usize);
                if self.free_cell(cc, rr) && best.is_none_or(|(_, b)| d2 < b) {
                    best = Some(((cc, rr), d2));
                }
            }
        }
        best.map(|(cell, _)| cell)
    }

    /// A path from `start` to `goal` (world, m) for the base's origin.
    pub fn plan(&self, start: [f64; 2], goal: [f64; 2]) -> Result<Path, PlanError> {
        let cm = &self.costmap;
        let outside = |which, p: [f64; 2]| PlanError::Outside {
            which,
            x_m: p[0],
            y_m: p[1],
        };
        let (sc, sr) = cm
            .cell_of(start[0], start[1])
            .ok_or_else(|| outside("start", start))?;
        let (gc, gr) = cm
            .cell_of(goal[0], goal[1])
            .ok_or_else(|| outside("goal", goal))?;
        if !self.free_cell(gc, gr) {
            return Err(self.blocked("goal", goal));
        }
        let (from, escaped) = if self.free_cell(sc, sr) {
            ((sc, sr), false)
        } else {
            (
                self.escape(sc, sr)
                    .ok_or_else(|| self.blocked("start", start))?,
                true,
            )
        };
        let w = cm.width;
        let node = |c: usize, r: usize| (r * w + c) as u32;
        let goal_node = node(gc, gr);
        let (gcol, grow) = (gc as i64, gr as i64);
        let result = astar(
            &node(from.0, from.1),
            |&n| {
                let (c, r) = ((n as usize % w) as i64, (n as usize / w) as i64);
                let mut out = Vec::with_capacity(8);
                for (dc, dr) in [
                    (1, 0),
                    (-1, 0),
                    (0, 1),
                    (0, -1),
                    (1, 1),
                    (1, -1),
                    (-1, 1),
                    (-1, -1),
                ] {
                    let (cc, rr) = (c + dc, r + dr);
                    if cc < 0 || rr < 0 || cc >= w as i64 || rr >= cm.height as i64 {
                        continue;
                    }
                    let (cu, ru) = (cc as usize, rr as usize);
                    if !self.free_cell(cu, ru) {
                        continue;
                    }
                    let diagonal = dc != 0 && dr != 0;
                    if diagonal
                        && (!self.free_cell(cu, r as usize) || !self.free_cell(c as usize, ru))
                    {
                        continue;
                    }
                    let base = if diagonal { DIAGONAL } else { STRAIGHT };
                    let pen = cm.penalty[cm.index(cu, ru)];
                    let cost = (f64::from(base) * (1.0 + f64::from(pen))).round() as u32;
                    out.push((node(cu, ru), cost));
                }
                out
            },
            |&n| {
                let (c, r) = ((n as usize % w) as i64, (n as usize / w) as i64);
                let (dx, dy) = ((c - gcol).unsigned_abs(), (r - grow).unsigned_abs());
                let (lo, hi) = (dx.min(dy) as u32, dx.max(dy) as u32);
                STRAIGHT * hi + (DIAGONAL - STRAIGHT) * lo
            },
            |&n| n == goal_node,
        );
        let (nodes, _) = result.ok_or(PlanError::Unreachable { start, goal })?;
        let cells: Vec<(usize, usize)> = nodes
            .iter()
            .map(|&n| (n as usize % w, n as usize / w))
            .collect();
        let mut pts: Vec<[f64; 2]> = cells.iter().map(|&(c, r)| cm.cell_centre(c, r)).collect();
        // Exact ends: the robot's position (or its escape cell after it) and the goal.
        if escaped {
            pts.insert(0, start);
        } else {
            pts[0] = start;
        }
        // start and goal in one cell: the path is the two points
        if pts.len() == 1 {
            pts.push(goal);
        } else {
            let last = pts.len() - 1;
            pts[last] = goal;
        }
        let pts = if self.params.smooth {
            self.smooth(&pts, escaped)
        } else {
            pts
        };
        Ok(Path::new(dedup(pts)))
    }

    /// Line-of-sight string pulling (see the module docs). With an escaped start the first
    /// leg (start → escape cell) is kept as it is.
    fn smooth(&self, pts: &[[f64; 2]], escaped: bool) -> Vec<[f64; 2]> {
        let cm = &self.costmap;
        let clearance: Vec<f64> = pts.iter().map(|p| cm.clearance_m(p[0], p[1])).collect();
        let mut out = vec![pts[0]];
        let mut i = 0;
        if escaped && pts.len() > 1 {
            out.push(pts[1]);
            i = 1;
        }
        while i < pts.len() - 1 {
            let mut j = i + 1;
            let mut min_orig = clearance[i].min(clearance[j]);
            while j + 1 < pts.len() {
                let cand = j + 1;
                let need = min_orig.min(clearance[cand]) - self.params.smoothing_slack_m;
                if self.in_sight(pts[i], pts[cand], need) {
                    min_orig = min_orig.min(clearance[cand]);
                    j = cand;
                } else {
                    break;
                }
            }
            out.push(pts[j]);
            i = j;
        }
        out
    }

    /// Whether a straight segment crosses only non-lethal cells, each with clearance ≥
    /// `min_clearance_m`.
    pub fn in_sight(&self, a: [f64; 2], b: [f64; 2], min_clearance_m: f64) -> bool {
        let cm = &self.costmap;
        cm.cells_on_segment(a, b).is_some_and(|cells| {
            cells.iter().all(|&(c, r)| {
                let i = cm.index(c, r);
                !cm.lethal[i] && f64::from(cm.distance_m[i]) >= min_clearance_m
            })
        })
    }
}

fn dedup(mut pts: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    pts.dedup_by(|b, a| (b[0] - a[0]).hypot(b[1] - a[1]) < 1e-9);
    pts
}

#[cfg(test)]
mod tests {
    use super::super::costmap::InflationParams;
    use super::super::map::OccupancyGrid;
    use super::*;
    use proptest::prelude::*;
    use std::sync::OnceLock;

    fn planner() -> &'static Planner {
        static P: OnceLock<Planner> = OnceLock::new();
        P.get_or_init(|| {
            Planner::new(
                Costmap::new(&OccupancyGrid::paper_home(), InflationParams::default()),
                PlannerParams::default(),
            )
        })
    }

    /// Every cell a path's segments pass through, checked against the inflated map.
    fn crosses_only_free_cells(p: &Planner, path: &Path) -> bool {
        path.points.windows(2).all(|s| {
            p.costmap
                .cells_on_segment(s[0], s[1])
                .is_some_and(|cells| cells.iter().all(|&(c, r)| p.free_cell(c, r)))
        })
    }

    #[test]
    fn bedroom_to_kitchen_goes_through_the_middle_of_both_doorways() {
        let p = planner();
        let path = p.plan([4.3, 2.45], [7.8, 3.6]).unwrap();
        assert!(crosses_only_free_cells(p, &path));
        assert_eq!(path.points[0], [4.3, 2.45]);
        assert_eq!(path.end(), [7.8, 3.6]);
        assert!(path.points.len() < 12, "smoothed: {:?}", path.points);
        // Where it crosses the bedroom wall (x = 5) and the kitchen wall (x = 6.5).
        let crossing = |x: f64| {
            let s = path
                .points
                .windows(2)
                .find(|s| (s[0][0] - x) * (s[1][0] - x) <= 0.0)
                .unwrap();
            let t = (x - s[0][0]) / (s[1][0] - s[0][0]);
            s[0][1] + t * (s[1][1] - s[0][1])
        };
        // The door opening is y 2.04 (open leaf) – 2.9; the kitchen doorway 3.0 – 4.0.
        assert!((crossing(5.0) - 2.47).abs() < 0.08, "{}", crossing(5.0));
        assert!((crossing(6.5) - 3.5).abs() < 0.15, "{}", crossing(6.5));
        assert!(path.length_m() < 5.0, "{}", path.length_m());
    }

    #[test]
    fn blocked_and_unreachable_ends_are_clear_errors() {
        let p = planner();
        let e = p.plan([4.3, 2.45], [8.5, 2.4]).unwrap_err();
        assert!(matches!(e, PlanError::Blocked { which: "goal", .. }), "{e}");
        assert!(e.to_string().contains("goal (8.50, 2.40)"), "{e}");
        let e = p.plan([3.0, 2.5], [7.8, 3.6]).unwrap_err();
        assert!(
            matches!(e, PlanError::Blocked { which: "start", .. }),
            "{e}"
        );
        let e = p.plan([4.3, 2.45], [20.0, 1.0]).unwrap_err();
        assert!(matches!(e, PlanError::Outside { which: "goal", .. }));
        // Free cells outside the house's walls cannot be reached from inside.
        let mut grid = OccupancyGrid::new(30, 10, 0.1, [0.0, 0.0]);
        for r in 0..10 {
            grid.cells[r * 30 + 15] = super::super::map::Occupancy::Occupied;
        }
        let walled = Planner::new(
            Costmap::new(&grid, InflationParams::default()),
            PlannerParams::default(),
        );
        let e = walled.plan([0.5, 0.5], [2.5, 0.5]).unwrap_err();
        assert!(matches!(e, PlanError::Unreachable { .. }), "{e}");
    }

    #[test]
    fn a_start_close_to_a_wall_leaves_through_the_nearest_free_cell() {
        let p = planner();
        // 0.3 m from the bedroom's east wall: inside the inflation zone, not on the wall.
        let start = [4.65, 3.5];
        assert!(!p.costmap.is_free(start[0], start[1]));
        let path = p.plan(start, [4.0, 3.6]).unwrap();
        assert_eq!(path.points[0], start);
        assert!(p.costmap.is_free(path.points[1][0], path.points[1][1]));
        assert!((path.points[1][0] - start[0]).hypot(path.points[1][1] - start[1]) <= 0.4);
    }

    #[test]
    fn start_and_goal_in_one_cell_keep_both_ends() {
        // the case proptest found: both points inside the same 5 cm cell
        let p = planner();
        let (start, goal) = ([4.2525, 3.3234], [4.2733, 3.3025]);
        let path = p.plan(start, goal).unwrap();
        assert_eq!(path.points[0], start);
        assert_eq!(path.end(), goal);
    }

    fn free_cells() -> &'static Vec<(usize, usize)> {
        static F: OnceLock<Vec<(usize, usize)>> = OnceLock::new();
        F.get_or_init(|| {
            let cm = &planner().costmap;
            (0..cm.height)
                .flat_map(|r| (0..cm.width).map(move |c| (c, r)))
                .filter(|&(c, r)| !cm.lethal[cm.index(c, r)])
                .collect()
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        #[test]
        fn planned_paths_cross_only_free_inflated_cells(a in 0usize..1_000_000, b in 0usize..1_000_000,
                                                        ja in 0.05f64..0.95, jb in 0.05f64..0.95) {
            let p = planner();
            let cells = free_cells();
            let (ca, cb) = (cells[a % cells.len()], cells[b % cells.len()]);
            let res = p.costmap.resolution_m;
            let [ax, ay] = p.costmap.cell_centre(ca.0, ca.1);
            let [bx, by] = p.costmap.cell_centre(cb.0, cb.1);
            let start = [ax + (ja - 0.5) * res, ay + (jb - 0.5) * res];
            let goal = [bx + (jb - 0.5) * res, by + (ja - 0.5) * res];
            match p.plan(start, goal) {
                Ok(path) => {
                    prop_assert_eq!(path.points[0], start);
                    prop_assert_eq!(path.end(), goal);
                    prop_assert!(crosses_only_free_cells(p, &path));
                }
                // The home's free space is connected except for pockets the inflation cuts off;
                // only `Unreachable` is acceptable between free cells.
                Err(e) => prop_assert!(matches!(e, PlanError::Unreachable { .. }), "{}", e),
            }
        }
    }
}
