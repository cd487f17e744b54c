//! [`Costmap`]: the occupancy grid inflated for the base, in the manner of Nav2's inflation
//! layer. Every cell gets its Euclidean distance to the nearest obstacle cell (exact distance
//! transform, Felzenszwalb & Huttenlocher 2012); cells closer than the inflation radius are
//! lethal for the base's origin, and beyond it a decaying penalty keeps paths away from
//! obstacles, so in a doorway the cheapest path is its middle.

use super::map::{Occupancy, OccupancyGrid};
use crate::robot::kinematics::base_circumscribed_radius_m;

/// How obstacles are inflated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InflationParams {
    /// Cells whose centre is within this distance (m) of an obstacle cell's centre are lethal:
    /// the circumscribed radius plus [`InflationParams::margin_m`].
    pub inflation_radius_m: f64,
    /// Extra clearance (m) over the circumscribed radius: map discretisation and tracking error.
    pub margin_m: f64,
    /// Penalty at the edge of the lethal zone, as a fraction of a step's length.
    pub penalty_weight: f64,
    /// Exponential decay of the penalty with distance beyond the radius (1/m), like Nav2's
    /// `cost_scaling_factor`.
    pub cost_scaling_per_m: f64,
}

impl Default for InflationParams {
    /// 0.30 m circumscribed + 0.05 m margin: the 0.86 m bedroom door leaves a 0.15 m lane for
    /// the base's origin. Penalty 2 × the step at the lethal edge, decaying at 5 /m (our
    /// choice: about 0.35 in the middle of the 1.4 m hallway, so paths keep to it).
    fn default() -> Self {
        let margin_m = 0.05;
        Self {
            inflation_radius_m: base_circumscribed_radius_m() + margin_m,
            margin_m,
            penalty_weight: 2.0,
            cost_scaling_per_m: 5.0,
        }
    }
}

/// The inflated grid the planner searches.
#[derive(Clone, Debug, PartialEq)]
pub struct Costmap {
    pub width: usize,
    pub height: usize,
    pub resolution_m: f64,
    pub origin_m: [f64; 2],
    pub params: InflationParams,
    /// Distance (m) from each cell's centre to the nearest obstacle cell's centre.
    pub distance_m: Vec<f32>,
    /// Whether the base's origin may not be in a cell (obstacle or within the radius).
    pub lethal: Vec<bool>,
    /// Extra cost of entering a cell, as a fraction of the step length (0 far from obstacles).
    pub penalty: Vec<f32>,
    /// The underlying obstacle cells (occupied or unknown).
    pub obstacle: Vec<bool>,
}

impl Costmap {
    /// Inflates a grid; unknown cells count as obstacles.
    pub fn new(grid: &OccupancyGrid, params: InflationParams) -> Self {
        let (w, h) = (grid.width, grid.height);
        let obstacle: Vec<bool> = grid.cells.iter().map(|c| *c != Occupancy::Free).collect();
        let d2 = squared_distance_transform(&obstacle, w, h);
        let res = grid.resolution_m;
        let distance_m: Vec<f32> = d2.iter().map(|d| (d.sqrt() * res) as f32).collect();
        let r = params.inflation_radius_m;
        let lethal = distance_m
            .iter()
            .map(|d| f64::from(*d) <= r + 1e-9)
            .collect();
        let penalty = distance_m
            .iter()
            .map(|d| {
                let beyond = (f64::from(*d) - r).max(0.0);
                (params.penalty_weight * (-params.cost_scaling_per_m * beyond).exp()) as f32
            })
            .collect();
        Self {
            width: w,
            height: h,
            resolution_m: res,
            origin_m: grid.origin_m,
            params,
            distance_m,
            lethal,
            penalty,
            obstacle,
        }
    }

    pub fn index(&self, col: usize, row: usize) -> usize {
        row * self.width + col
    }

    /// The cell (column, row) holding a world point, if inside.
    pub fn cell_of(&self, x_m: f64, y_m: f64) -> Option<(usize, usize)> {
        super::map::cell_in(
            self.origin_m,
            self.resolution_m,
            (self.width, self.height),
            x_m,
            y_m,
        )
    }

    pub fn cell_centre(&self, col: usize, row: usize) -> [f64; 2] {
        [
            self.origin_m[0] + (col as f64 + 0.5) * self.resolution_m,
            self.origin_m[1] + (row as f64 + 0.5) * self.resolution_m,
        ]
    }

    /// Whether the base's origin may be at this world point (inside the map, not lethal).
    pub fn is_free(&self, x_m: f64, y_m: f64) -> bool {
        self.cell_of(x_m, y_m)
            .is_some_and(|(c, r)| !self.lethal[self.index(c, r)])
    }

    /// Distance (m) to the nearest obstacle at a world point (0 outside the map).
    pub fn clearance_m(&self, x_m: f64, y_m: f64) -> f64 {
        self.cell_of(x_m, y_m)
            .map_or(0.0, |(c, r)| f64::from(self.distance_m[self.index(c, r)]))
    }

    /// Every cell a straight segment between two world points passes through (grid traversal
    /// after Amanatides & Woo; a segment through a cell corner lists both side cells). `None`
    /// when an end is outside the map.
    pub fn cells_on_segment(&self, a: [f64; 2], b: [f64; 2]) -> Option<Vec<(usize, usize)>> {
        let (mut c, mut r) = self.cell_of(a[0], a[1])?;
        let (c1, r1) = self.cell_of(b[0], b[1])?;
        let mut out = vec![(c, r)];
        let res = self.resolution_m;
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let step_c: i64 = if dx > 0.0 { 1 } else { -1 };
        let step_r: i64 = if dy > 0.0 { 1 } else { -1 };
        let next_boundary = |p: f64, o: f64, i: usize, step: i64| {
            o + (i as f64 + if step > 0 { 1.0 } else { 0.0 }) * res - p
        };
        let mut t_max_c = if dx != 0.0 {
            next_boundary(a[0], self.origin_m[0], c, step_c) / dx
        } else {
            f64::INFINITY
        };
        let mut t_max_r = if dy != 0.0 {
            next_boundary(a[1], self.origin_m[1], r, step_r) / dy
        } else {
            f64::INFINITY
        };
        let t_delta_c = if dx != 0.0 {
            res / dx.abs()
        } else {
            f64::INFINITY
        };
        let t_delta_r = if dy != 0.0 {
            res / dy.abs()
        } else {
            f64::INFINITY
        };
        // Walk the crossings with t in [0, 1]; the end cell comes from `cell_of` (boundary
        // rounding may disagree by a hair with the walk, so it is appended if missing).
        loop {
            let t_next = t_max_c.min(t_max_r);
            if t_next > 1.0 || (c, r) == (c1, r1) {
                break;
            }
            let tie = (t_max_c - t_max_r).abs() < 1e-12;
            let cn = c as i64 + step_c;
            let rn = r as i64 + step_r;
            let inside = |cc: i64, rr: i64| {
                cc >= 0 && rr >= 0 && (cc as usize) < self.width && (rr as usize) < self.height
            };
            if tie {
                // Through a corner: both neighbours are touched.
                if inside(cn, r as i64) {
                    out.push((cn as usize, r));
                }
                if inside(c as i64, rn) {
                    out.push((c, rn as usize));
                }
                if !inside(cn, rn) {
                    break;
                }
                (c, r) = (cn as usize, rn as usize);
                t_max_c += t_delta_c;
                t_max_r += t_delta_r;
            } else if t_max_c < t_max_r {
                if !inside(cn, r as i64) {
                    break;
                }
                c = cn as usize;
                t_max_c += t_delta_c;
            } else {
                if !inside(c as i64, rn) {
                    break;
                }
                r = rn as usize;
                t_max_r += t_delta_r;
            }
            out.push((c, r));
        }
        if out.last() != Some(&(c1, r1)) {
            out.push((c1, r1));
        }
        Some(out)
    }
}

const INF: f64 = 1e20;

/// Exact squared Euclidean distance (in cells²) from every cell to the nearest `true` cell.
fn squared_distance_transform(obstacle: &[bool], w: usize, h: usize) -> Vec<f64> {
    let mut grid: Vec<f64> = obstacle
        .iter()
        .map(|o| if *o { 0.0 } else { INF })
        .collect();
    let n = w.max(h);
    let (mut f, mut d, mut v, mut z) = (
        vec![0.0; n],
        vec![0.0; n],
        vec![0usize; n],
        vec![0.0; n + 1],
    );
    for col in 0..w {
        for row in 0..h {
            f[row] = grid[row * w + col];
        }
        edt_1d(&f[..h], &mut d[..h], &mut v, &mut z);
        for row in 0..h {
            grid[row * w + col] = d[row];
        }
    }
    for row in 0..h {
        f[..w].copy_from_slice(&grid[row * w..(row + 1) * w]);
        edt_1d(&f[..w], &mut d[..w], &mut v, &mut z);
        grid[row * w..(row + 1) * w].copy_from_slice(&d[..w]);
    }
    grid
}

/// One dimension of the distance transform: the lower envelope of parabolas.
fn edt_1d(f: &[f64], d: &mut [f64], v: &mut [usize], z: &mut [f64]) {
    let n = f.len();
    if n == 0 {
        return;
    }
    let mut k = 0usize;
    v[0] = 0;
    z[0] = -INF;
    z[1] = INF;
    for q in 1..n {
        let mut s;
        loop {
            let p = v[k];
            s = ((f[q] + (q * q) as f64) - (f[p] + (p * p) as f64)) / (2.0 * (q as f64 - p as f64));
            if s <= z[k] && k > 0 {
                k -= 1;
            } else {
                break;
            }
        }
        if s <= z[k] {
            // k == 0 and the new parabola is lower everywhere to the left
            v[0] = q;
            z[0] = -INF;
            z[1] = INF;
            continue;
        }
        k += 1;
        v[k] = q;
        z[k] = s;
        z[k + 1] = INF;
    }
    k = 0;
    for (q, dq) in d.iter_mut().enumerate() {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let p = v[k];
        let diff = q as f64 - p as f64;
        *dq = diff * diff + f[p];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distance_transform_matches_brute_force() {
        let (w, h) = (23, 17);
        let mut obstacle = vec![false; w * h];
        for (i, o) in obstacle.iter_mut().enumerate() {
            *o = (i * 7919) % 53 == 0;
        }
        let d2 = squared_distance_transform(&obstacle, w, h);
        for r in 0..h {
            for c in 0..w {
                let mut best = INF;
                for rr in 0..h {
                    for cc in 0..w {
                        if obstacle[rr * w + cc] {
                            let dc = c as f64 - cc as f64;
                            let dr = r as f64 - rr as f64;
                            best = best.min(dc * dc + dr * dr);
                        }
                    }
                }
                assert_eq!(d2[r * w + c], best, "cell ({c}, {r})");
            }
        }
    }

    #[test]
    fn the_bedroom_door_leaves_a_lane_in_its_middle() {
        let cm = Costmap::new(&OccupancyGrid::paper_home(), InflationParams::default());
        assert!((base_circumscribed_radius_m() - 0.2995).abs() < 1e-3);
        assert!(cm.is_free(5.0, 2.475), "middle of the door");
        assert!(
            !cm.is_free(5.0, 2.2) && !cm.is_free(5.0, 2.75),
            "door jambs inflated"
        );
        // The penalty falls away from the walls: the hallway's middle is cheaper than its side.
        let mid = cm.penalty[cm.index(
            cm.cell_of(5.75, 3.5).unwrap().0,
            cm.cell_of(5.75, 3.5).unwrap().1,
        )];
        let side = cm.penalty[cm.index(
            cm.cell_of(5.45, 3.5).unwrap().0,
            cm.cell_of(5.45, 3.5).unwrap().1,
        )];
        assert!(mid < side, "{mid} vs {side}");
    }

    #[test]
    fn segment_traversal_lists_every_cell_crossed() {
        let cm = Costmap::new(
            &OccupancyGrid::new(10, 10, 1.0, [0.0, 0.0]),
            InflationParams::default(),
        );
        let cells = cm.cells_on_segment([0.5, 0.5], [3.5, 1.5]).unwrap();
        assert_eq!(cells.first(), Some(&(0, 0)));
        assert_eq!(cells.last(), Some(&(3, 1)));
        // Dense sampling never finds a cell the traversal missed.
        for i in 0..=1000 {
            let t = i as f64 / 1000.0;
            let p = [0.5 + 3.0 * t, 0.5 + 1.0 * t];
            let cell = cm.cell_of(p[0], p[1]).unwrap();
            assert!(cells.contains(&cell), "{cell:?}");
        }
        // Through a corner exactly: both side cells.
        let diag = cm.cells_on_segment([0.5, 0.5], [2.5, 2.5]).unwrap();
        assert!(diag.contains(&(1, 0)) && diag.contains(&(0, 1)) && diag.contains(&(2, 2)));
    }
}
