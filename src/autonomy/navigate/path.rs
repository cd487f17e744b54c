//! [`Path`]: a planned polyline in the world frame (m), with arc length, projection of the
//! robot onto it and points at a distance along it (what the follower and the gate need).

use serde::{Deserialize, Serialize};

/// A polyline of world points (m), start first, with cumulative arc length.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Path {
    pub points: Vec<[f64; 2]>,
    /// `cumulative_m[i]` is the length along the path to `points[i]`.
    pub cumulative_m: Vec<f64>,
}

/// Where a point projects onto a path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projection {
    /// The segment index (`points[i]` → `points[i + 1]`).
    pub segment: usize,
    /// The nearest point on the path.
    pub point: [f64; 2],
    /// Distance (m) from the point to the path.
    pub distance_m: f64,
    /// Arc length (m) of the nearest point.
    pub along_m: f64,
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (b[0] - a[0]).hypot(b[1] - a[1])
}

impl Path {
    /// A path through the given points (at least one).
    pub fn new(points: Vec<[f64; 2]>) -> Self {
        let mut cumulative_m = Vec::with_capacity(points.len());
        let mut s = 0.0;
        for (i, p) in points.iter().enumerate() {
            if i > 0 {
                s += dist(points[i - 1], *p);
            }
            cumulative_m.push(s);
        }
        Self {
            points,
            cumulative_m,
        }
    }

    pub fn length_m(&self) -> f64 {
        self.cumulative_m.last().copied().unwrap_or(0.0)
    }

    pub fn end(&self) -> [f64; 2] {
        self.points.last().copied().unwrap_or([0.0, 0.0])
    }

    /// The nearest point of the path to `p` among points whose arc length lies in
    /// `min_along_m..=max_along_m` (segments are clipped to the window).
    pub fn project(&self, p: [f64; 2], min_along_m: f64, max_along_m: f64) -> Projection {
        let mut best = Projection {
            segment: 0,
            point: self.points[0],
            distance_m: dist(p, self.points[0]),
            along_m: 0.0,
        };
        let mut best_set = false;
        for i in 0..self.points.len().saturating_sub(1) {
            let (s0, s1) = (self.cumulative_m[i], self.cumulative_m[i + 1]);
            if s1 < min_along_m || s0 > max_along_m {
                continue;
            }
            let (a, b) = (self.points[i], self.points[i + 1]);
            let len = s1 - s0;
            let t = if len > 0.0 {
                (((p[0] - a[0]) * (b[0] - a[0]) + (p[1] - a[1]) * (b[1] - a[1])) / (len * len))
                    .clamp(0.0, 1.0)
            } else {
                0.0
            };
            let t_min = if len > 0.0 {
                ((min_along_m - s0) / len).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let t_max = if len > 0.0 {
                ((max_along_m - s0) / len).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let t = t.clamp(t_min, t_max);
            let q = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
            let d = dist(p, q);
            if !best_set || d < best.distance_m {
                best = Projection {
                    segment: i,
                    point: q,
                    distance_m: d,
                    along_m: s0 + t * len,
                };
                best_set = true;
            }
        }
        if !best_set && self.points.len() == 1 {
            best.distance_m = dist(p, self.points[0]);
        }
        best
    }

    /// The point at arc length `along_m` (clamped to the path).
    pub fn point_at(&self, along_m: f64) -> [f64; 2] {
        if self.points.len() == 1 || along_m <= 0.0 {
            return self.points[0];
        }
        if along_m >= self.length_m() {
            return self.end();
        }
        let i = self
            .cumulative_m
            .partition_point(|s| *s <= along_m)
            .saturating_sub(1);
        let i = i.min(self.points.len() - 2);
        let (s0, s1) = (self.cumulative_m[i], self.cumulative_m[i + 1]);
        let t = if s1 > s0 {
            (along_m - s0) / (s1 - s0)
        } else {
            0.0
        };
        let (a, b) = (self.points[i], self.points[i + 1]);
        [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projection_and_points_along_an_l_shaped_path() {
        let p = Path::new(vec![[0.0, 0.0], [2.0, 0.0], [2.0, 1.0]]);
        assert_eq!(p.length_m(), 3.0);
        let q = p.project([1.0, 0.3], 0.0, 10.0);
        assert_eq!(q.segment, 0);
        assert!((q.along_m - 1.0).abs() < 1e-12 && (q.distance_m - 0.3).abs() < 1e-12);
        let q = p.project([2.4, 0.5], 0.0, 10.0);
        assert_eq!(q.segment, 1);
        assert!((q.along_m - 2.5).abs() < 1e-12);
        // A window keeps the projection from jumping back.
        let q = p.project([1.0, 0.0], 2.2, 10.0);
        assert!(q.along_m >= 2.2 - 1e-12);
        assert_eq!(p.point_at(2.5), [2.0, 0.5]);
        assert_eq!(p.point_at(9.0), [2.0, 1.0]);
    }
}
