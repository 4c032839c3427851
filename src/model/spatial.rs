//! Spatial (6-D) vector algebra in the style of Featherstone, *Rigid Body Dynamics Algorithms*
//! (2008), chapter 2, written with plain 3-vectors so the hot loops stay allocation-free.
//!
//! A [`Motion`] is a twist or a spatial acceleration `(angular, linear)`, the linear part being the
//! velocity of the point at the frame's origin. A [`Wrench`] is a spatial force `(moment, force)`,
//! the moment taken about the frame's origin. A [`Placement`] is the pose of a child frame in its
//! parent frame; it moves motions and wrenches between the two frames.

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

/// A spatial motion vector (twist or spatial acceleration).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Motion {
    /// Angular velocity (rad/s) or angular acceleration (rad/s^2).
    pub angular: Vector3<f64>,
    /// Velocity (m/s) or spatial acceleration (m/s^2) of the point at the frame's origin.
    pub linear: Vector3<f64>,
}

/// A spatial force: a moment about the frame's origin and a force.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Wrench {
    /// Moment about the frame's origin, N m.
    pub moment: Vector3<f64>,
    /// Force, N.
    pub force: Vector3<f64>,
}

impl Motion {
    /// A motion from its angular and linear parts.
    pub fn new(angular: Vector3<f64>, linear: Vector3<f64>) -> Self {
        Self { angular, linear }
    }

    /// The zero motion.
    pub fn zero() -> Self {
        Self::default()
    }

    /// Motion cross product `self x m` (Featherstone's `crm`).
    pub fn cross_motion(&self, m: &Motion) -> Motion {
        Motion {
            angular: self.angular.cross(&m.angular),
            linear: self.angular.cross(&m.linear) + self.linear.cross(&m.angular),
        }
    }

    /// Force cross product `self x* f` (Featherstone's `crf`).
    pub fn cross_force(&self, f: &Wrench) -> Wrench {
        Wrench {
            moment: self.angular.cross(&f.moment) + self.linear.cross(&f.force),
            force: self.angular.cross(&f.force),
        }
    }

    /// `self + k * other`.
    pub fn add_scaled(&self, other: &Motion, k: f64) -> Motion {
        Motion {
            angular: self.angular + other.angular * k,
            linear: self.linear + other.linear * k,
        }
    }

    /// The power of a wrench on this motion, `f . v` (W).
    pub fn dot(&self, f: &Wrench) -> f64 {
        self.angular.dot(&f.moment) + self.linear.dot(&f.force)
    }
}

impl std::ops::Add for Motion {
    type Output = Motion;
    fn add(self, o: Motion) -> Motion {
        Motion::new(self.angular + o.angular, self.linear + o.linear)
    }
}

impl std::ops::Neg for Motion {
    type Output = Motion;
    fn neg(self) -> Motion {
        Motion::new(-self.angular, -self.linear)
    }
}

impl Wrench {
    /// A wrench from its moment and force.
    pub fn new(moment: Vector3<f64>, force: Vector3<f64>) -> Self {
        Self { moment, force }
    }

    /// The zero wrench.
    pub fn zero() -> Self {
        Self::default()
    }

    /// The same wrench with its moment taken about `point` instead of the origin
    /// (both in the same frame).
    pub fn moment_about(&self, point: &Point3<f64>) -> Vector3<f64> {
        self.moment - point.coords.cross(&self.force)
    }
}

impl std::ops::Add for Wrench {
    type Output = Wrench;
    fn add(self, o: Wrench) -> Wrench {
        Wrench::new(self.moment + o.moment, self.force + o.force)
    }
}

impl std::ops::AddAssign for Wrench {
    fn add_assign(&mut self, o: Wrench) {
        self.moment += o.moment;
        self.force += o.force;
    }
}

impl std::ops::Sub for Wrench {
    type Output = Wrench;
    fn sub(self, o: Wrench) -> Wrench {
        Wrench::new(self.moment - o.moment, self.force - o.force)
    }
}

impl std::ops::Neg for Wrench {
    type Output = Wrench;
    fn neg(self) -> Wrench {
        Wrench::new(-self.moment, -self.force)
    }
}

/// The pose of a child frame in its parent frame: `p_parent = rot * p_child + pos`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// Rotation taking child coordinates to parent coordinates.
    pub rot: Matrix3<f64>,
    /// The child frame's origin in parent coordinates, m.
    pub pos: Vector3<f64>,
}

impl Default for Placement {
    fn default() -> Self {
        Self::identity()
    }
}

impl Placement {
    /// The identity placement.
    pub fn identity() -> Self {
        Self {
            rot: Matrix3::identity(),
            pos: Vector3::zeros(),
        }
    }

    /// From an isometry (child in parent).
    pub fn from_isometry(iso: &Isometry3<f64>) -> Self {
        Self {
            rot: *iso.rotation.to_rotation_matrix().matrix(),
            pos: iso.translation.vector,
        }
    }

    /// As an isometry (child in parent).
    pub fn to_isometry(&self) -> Isometry3<f64> {
        let rot = Rotation3::from_matrix_unchecked(self.rot);
        Isometry3::from_parts(
            Translation3::from(self.pos),
            UnitQuaternion::from_rotation_matrix(&rot),
        )
    }

    /// Composition: `self` is B in A, `other` is C in B; the result is C in A.
    pub fn compose(&self, other: &Placement) -> Placement {
        Placement {
            rot: self.rot * other.rot,
            pos: self.rot * other.pos + self.pos,
        }
    }

    /// The inverse placement (parent in child).
    pub fn inverse(&self) -> Placement {
        let rt = self.rot.transpose();
        Placement {
            rot: rt,
            pos: -(rt * self.pos),
        }
    }

    /// A point given in child coordinates, in parent coordinates.
    pub fn transform_point(&self, p: &Point3<f64>) -> Point3<f64> {
        Point3::from(self.rot * p.coords + self.pos)
    }

    /// A motion given in parent coordinates, in child coordinates.
    pub fn motion_to_child(&self, m: &Motion) -> Motion {
        let rt = self.rot.transpose();
        Motion {
            angular: rt * m.angular,
            linear: rt * (m.linear - self.pos.cross(&m.angular)),
        }
    }

    /// A motion given in child coordinates, in parent coordinates.
    pub fn motion_to_parent(&self, m: &Motion) -> Motion {
        let w = self.rot * m.angular;
        Motion {
            angular: w,
            linear: self.rot * m.linear + self.pos.cross(&w),
        }
    }

    /// A wrench given in child coordinates, in parent coordinates.
    pub fn wrench_to_parent(&self, f: &Wrench) -> Wrench {
        let force = self.rot * f.force;
        Wrench {
            moment: self.rot * f.moment + self.pos.cross(&force),
            force,
        }
    }

    /// A wrench given in parent coordinates, in child coordinates.
    pub fn wrench_to_child(&self, f: &Wrench) -> Wrench {
        let rt = self.rot.transpose();
        Wrench {
            moment: rt * (f.moment - self.pos.cross(&f.force)),
            force: rt * f.force,
        }
    }
}

/// Rotation by `angle` about the unit vector `axis` (Rodrigues' formula).
pub fn axis_rotation(axis: &Vector3<f64>, angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    let k = axis.cross_matrix();
    Matrix3::identity() + k * s + k * k * (1.0 - c)
}

/// The rigid-body inertia of a link about its frame's origin, stored as mass, first moment and
/// rotational inertia about the origin (Featherstone eq. 2.63).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpatialInertia {
    /// Mass, kg.
    pub mass: f64,
    /// Mass times the centre of mass, in the link frame, kg m.
    pub first_moment: Vector3<f64>,
    /// Rotational inertia about the link frame's origin, kg m^2.
    pub inertia_origin: Matrix3<f64>,
}

impl SpatialInertia {
    /// From mass, centre of mass (link frame) and rotational inertia about the centre of mass.
    pub fn new(mass: f64, com: &Vector3<f64>, inertia_com: &Matrix3<f64>) -> Self {
        let cx = com.cross_matrix();
        Self {
            mass,
            first_moment: com * mass,
            inertia_origin: inertia_com - cx * cx * mass,
        }
    }

    /// Momentum `I v` of the body moving with twist `v`.
    pub fn mul_motion(&self, v: &Motion) -> Wrench {
        let h = self.first_moment;
        Wrench {
            moment: self.inertia_origin * v.angular + h.cross(&v.linear),
            force: v.linear * self.mass - h.cross(&v.angular),
        }
    }
}

/// The rotation vector (axis times angle, rad) of a rotation matrix: the logarithm map of SO(3).
/// Uses `atan2` so small angles keep full precision (an `acos` of the trace loses half the digits
/// near the identity) and rounding can never produce NaN.
pub fn rotation_log(r: &Matrix3<f64>) -> Vector3<f64> {
    let v = Vector3::new(
        r[(2, 1)] - r[(1, 2)],
        r[(0, 2)] - r[(2, 0)],
        r[(1, 0)] - r[(0, 1)],
    ) * 0.5;
    let s = v.norm();
    let c = ((r.trace() - 1.0) * 0.5).clamp(-1.0, 1.0);
    let angle = s.atan2(c);
    if s > 1e-9 {
        return v * (angle / s);
    }
    if c > 0.0 {
        // Near the identity: angle ~ s, and v is already axis * angle to first order.
        return v;
    }
    // Near a half turn: the axis from the symmetric part, R + I = 2 a a^T.
    let b = (r + Matrix3::identity()) * 0.5;
    let (k, _) = (0..3)
        .map(|i| (i, b[(i, i)]))
        .fold(
            (0, f64::NEG_INFINITY),
            |acc, x| if x.1 > acc.1 { x } else { acc },
        );
    let col = b.column(k).into_owned();
    let axis = col / col.norm().max(1e-300);
    axis * angle
}
