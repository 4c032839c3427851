//! Contact wrenches at the feet. The total wrench the motion requires comes from
//! [`crate::model::Robot::required_contact_wrench`] (FC1); in double support this module splits it
//! between the two feet by the minimum-norm solution (the paper's FC2, eq. 7, "minimise the
//! internal force"): of all pairs of foot wrenches that add up to the total, the one with the least
//! sum of squared components, each foot's wrench taken at its own sole point in world axes.
//!
//! A walking robot does not share its weight that way at the ends of double support: the foot
//! about to lift must be unloaded when it leaves, and the foot that has just landed starts from no
//! load. [`split_weighted`] is the weighted minimum-norm solution that gives this load transfer: a
//! share `s` in [0, 1] weights the second foot (`1 - s` the first); `s = 0` puts the whole wrench on
//! the first foot, exactly as in single support, `s = 1/2` is the plain minimum-norm split.

use super::spatial::Wrench;
use nalgebra::{Matrix6, Point3, Vector3, Vector6};

/// One foot's share of the contact wrench: in world axes, the moment about the foot's sole point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FootWrench {
    /// The sole point the moment is taken about (world).
    pub point: Point3<f64>,
    /// The wrench, world axes, moment about `point`.
    pub wrench: Wrench,
}

impl FootWrench {
    /// The same wrench with its moment about the world origin.
    pub fn about_origin(&self) -> Wrench {
        Wrench::new(
            self.wrench.moment + self.point.coords.cross(&self.wrench.force),
            self.wrench.force,
        )
    }

    /// The foot's centre of pressure on the plane z = `self.point.z`, if it pushes up.
    pub fn center_of_pressure(&self) -> Option<Point3<f64>> {
        let f = self.wrench.force;
        (f.z > 1e-9).then(|| {
            let m = self.wrench.moment;
            Point3::new(
                self.point.x - m.y / f.z,
                self.point.y + m.x / f.z,
                self.point.z,
            )
        })
    }
}

/// Split `total` (world axes, moment about the world origin) between two feet with sole points
/// `left` and `right` by the minimum-norm solution. The two wrenches add up to `total` exactly.
pub fn split_min_norm(total: &Wrench, left: &Point3<f64>, right: &Point3<f64>) -> [FootWrench; 2] {
    split_weighted(total, left, right, 0.5)
}

/// Split `total` (world axes, moment about the world origin) between two feet with sole points
/// `first` and `second`, the second foot's share of the load `share` (clamped to [0, 1]): the
/// weighted minimum-norm solution, least `|x_1|^2 / (1 - share) + |x_2|^2 / share`. The two wrenches
/// add up to `total` exactly; at `share = 0` the second foot's wrench is exactly zero (and at 1 the
/// first's), so the split joins single support continuously at both ends of double support.
pub fn split_weighted(
    total: &Wrench,
    first: &Point3<f64>,
    second: &Point3<f64>,
    share: f64,
) -> [FootWrench; 2] {
    let share = if share.is_nan() {
        0.5
    } else {
        share.clamp(0.0, 1.0)
    };
    let (left, right) = (first, second);
    // Unknown x = [n_l, f_l, n_r, f_r] (each at its own point); constraint A x = b with b the total
    // about the origin: f_l + f_r = f, n_l + p_l x f_l + n_r + p_r x f_r = n.
    // Weighted least-norm: x = W A^T (A W A^T)^-1 b, with A = [B_l, B_r],
    // B_p = [[I, [p]x], [0, I]] and W = diag((1 - share) I, share I).
    let block = |p: &Point3<f64>| {
        let mut b = Matrix6::identity();
        b.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&p.coords.cross_matrix());
        b
    };
    let (bl, br) = (block(left), block(right));
    let (wl, wr) = (1.0 - share, share);
    let aat = bl * bl.transpose() * wl + br * br.transpose() * wr;
    let b = Vector6::new(
        total.moment.x,
        total.moment.y,
        total.moment.z,
        total.force.x,
        total.force.y,
        total.force.z,
    );
    // A W A^T is symmetric positive definite (B_p is invertible and at least one weight is >= 1/2),
    // so Cholesky always succeeds.
    let y = aat
        .cholesky()
        .map(|c| c.solve(&b))
        .unwrap_or_else(Vector6::zeros);
    let unpack = |x: Vector6<f64>, p: &Point3<f64>| FootWrench {
        point: *p,
        wrench: Wrench::new(
            Vector3::new(x[0], x[1], x[2]),
            Vector3::new(x[3], x[4], x[5]),
        ),
    };
    [
        unpack(bl.transpose() * y * wl, left),
        unpack(br.transpose() * y * wr, right),
    ]
}

/// Move a wrench's moment (world axes, about the origin) to be about `point`.
pub fn at_point(total: &Wrench, point: &Point3<f64>) -> FootWrench {
    FootWrench {
        point: *point,
        wrench: Wrench::new(total.moment_about(point), total.force),
    }
}
