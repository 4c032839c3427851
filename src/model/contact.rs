//! Contact wrenches at the feet. The total wrench the motion requires comes from
//! [`crate::model::Robot::required_contact_wrench`] (FC1); in double support this module splits it
//! between the two feet by the minimum-norm solution (the paper's FC2, eq. 7, "minimise the
//! internal force"): of all pairs of foot wrenches that add up to the total, the one with the least
//! sum of squared components, each foot's wrench taken at its own sole point in world axes.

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
    // Unknown x = [n_l, f_l, n_r, f_r] (each at its own point); constraint A x = b with b the total
    // about the origin: f_l + f_r = f, n_l + p_l x f_l + n_r + p_r x f_r = n.
    // Least-norm: x = A^T (A A^T)^-1 b, with A = [B_l, B_r], B_p = [[I, [p]x], [0, I]].
    let block = |p: &Point3<f64>| {
        let mut b = Matrix6::identity();
        b.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&p.coords.cross_matrix());
        b
    };
    let (bl, br) = (block(left), block(right));
    let aat = bl * bl.transpose() + br * br.transpose();
    let b = Vector6::new(
        total.moment.x,
        total.moment.y,
        total.moment.z,
        total.force.x,
        total.force.y,
        total.force.z,
    );
    // A A^T is symmetric positive definite (B_p is invertible), so Cholesky always succeeds.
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
        unpack(bl.transpose() * y, left),
        unpack(br.transpose() * y, right),
    ]
}

/// Move a wrench's moment (world axes, about the origin) to be about `point`.
pub fn at_point(total: &Wrench, point: &Point3<f64>) -> FootWrench {
    FootWrench {
        point: *point,
        wrench: Wrench::new(total.moment_about(point), total.force),
    }
}
