//! The zero-moment point and the support polygon.
//!
//! The ZMP is computed from the total contact wrench (world axes, moment about the origin) as the
//! point on the floor z = 0 about which the wrench has no horizontal moment; for a robot in contact
//! only with the floor this equals the paper's eqs. (9) and (10) with the rotational inertia terms.
//! The support polygon is the convex hull of the bottom faces of the feet's collision boxes in
//! contact, projected on the floor; [`ConvexPolygon::signed_distance`] is the margin (> 0 inside).

use super::spatial::Wrench;
use nalgebra::{Point2, Vector2};

/// The ZMP on the floor z = 0, or `None` when the vertical force does not push up.
pub fn zmp_from_wrench(total: &Wrench) -> Option<Point2<f64>> {
    let f = total.force;
    let n = total.moment;
    (f.z > 1e-9).then(|| Point2::new(-n.y / f.z, n.x / f.z))
}

/// A convex polygon on the floor, vertices counter-clockwise.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ConvexPolygon {
    vertices: Vec<Point2<f64>>,
}

fn cross(o: &Point2<f64>, a: &Point2<f64>, b: &Point2<f64>) -> f64 {
    (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
}

impl ConvexPolygon {
    /// The convex hull of `points` (Andrew's monotone chain), counter-clockwise.
    pub fn hull(points: &[Point2<f64>]) -> Self {
        let mut pts: Vec<Point2<f64>> = points.to_vec();
        pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
        pts.dedup_by(|a, b| (a.x - b.x).abs() < 1e-12 && (a.y - b.y).abs() < 1e-12);
        if pts.len() < 3 {
            return Self { vertices: pts };
        }
        let mut hull: Vec<Point2<f64>> = Vec::with_capacity(pts.len() * 2);
        for pass in 0..2 {
            let start = hull.len();
            let iter: Box<dyn Iterator<Item = &Point2<f64>>> = if pass == 0 {
                Box::new(pts.iter())
            } else {
                Box::new(pts.iter().rev())
            };
            for p in iter {
                while hull.len() >= start + 2
                    && cross(&hull[hull.len() - 2], &hull[hull.len() - 1], p) <= 0.0
                {
                    hull.pop();
                }
                hull.push(*p);
            }
            hull.pop();
        }
        Self { vertices: hull }
    }

    /// The vertices, counter-clockwise.
    pub fn vertices(&self) -> &[Point2<f64>] {
        &self.vertices
    }

    /// Signed distance from `p` to the boundary: positive inside, negative outside, m.
    pub fn signed_distance(&self, p: &Point2<f64>) -> f64 {
        let n = self.vertices.len();
        if n == 0 {
            return f64::NEG_INFINITY;
        }
        let mut inside = n >= 3;
        let mut nearest = f64::INFINITY;
        for i in 0..n {
            let a = self.vertices[i];
            let b = self.vertices[(i + 1) % n];
            if n >= 3 && cross(&a, &b, p) < 0.0 {
                inside = false;
            }
            nearest = nearest.min(segment_distance(p, &a, &b));
        }
        if inside { nearest } else { -nearest }
    }

    /// The centroid of the vertices (for a rectangle, its centre).
    pub fn centroid(&self) -> Point2<f64> {
        let n = self.vertices.len().max(1) as f64;
        let s: Vector2<f64> = self.vertices.iter().map(|v| v.coords).sum();
        Point2::from(s / n)
    }
}

fn segment_distance(p: &Point2<f64>, a: &Point2<f64>, b: &Point2<f64>) -> f64 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let t = if len2 > 0.0 {
        ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + ab * t)).norm()
}
